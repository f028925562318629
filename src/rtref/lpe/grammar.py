"""The grammar of light path expressions (the report's appendix C, in BNF; see
:mod:`rtref.lpe` for the alphabet and the meaning), parsed by recursive descent into an
AST of tuples: ``("sym", frozenset of symbol indices)``, ``("cat", a, b)``,
``("alt", a, b)``, ``("star", a)``, ``("plus", a)``, ``("opt", a)``.
"""

from __future__ import annotations

from rtref.scene.errors import SceneError

ALPHABET = "LDGSE"
SYMBOL = {c: i for i, c in enumerate(ALPHABET)}
L_, D_, G_, S_, E_ = range(5)


class LPEError(SceneError):
    """A malformed light path expression (the message gives the column)."""


class _Parser:
    def __init__(self, text: str):
        self.text = text
        self.i = 0

    def fail(self, what: str, at: int | None = None):
        col = (self.i if at is None else at) + 1
        raise LPEError(f"light path expression {self.text!r} at column {col}: {what}")

    def peek(self) -> str | None:
        while self.i < len(self.text) and self.text[self.i] in " \t":
            self.i += 1
        return self.text[self.i] if self.i < len(self.text) else None

    def parse(self):
        if self.peek() is None:
            self.fail("empty expression, expected a vertex type (one of L D G S E)")
        node = self.re()
        if self.peek() is not None:
            c = self.peek()
            self.fail("unmatched ')'" if c == ")" else f"unexpected {c!r}")
        return node

    def re(self):
        node = self.branch()
        while self.peek() == "|":
            self.i += 1
            node = ("alt", node, self.branch())
        return node

    def branch(self):
        c = self.peek()
        if c is None or c in "|)":
            self.fail("empty alternative, expected a vertex type, '.', '[' or '('")
        node = self.expression()
        while self.peek() is not None and self.peek() not in "|)":
            node = ("cat", node, self.expression())
        return node

    def expression(self):
        node = self.term()
        c = self.peek()
        if c in ("*", "+", "?"):
            self.i += 1
            node = ({"*": "star", "+": "plus", "?": "opt"}[c], node)
            if self.peek() in ("*", "+", "?"):
                self.fail("a second repetition operator (appendix C allows one per term;"
                          " use parentheses, e.g. (D*)+)")
        return node

    def term(self):
        c = self.peek()
        if c == "(":
            start = self.i
            self.i += 1
            if self.peek() == ")":
                self.fail("empty group '()'")
            node = self.re()
            if self.peek() != ")":
                self.fail(f"'(' at column {start + 1} is not closed, expected ')'")
            self.i += 1
            return node
        if c == "[":
            return ("sym", self.cls())
        if c == ".":
            self.i += 1
            return ("sym", frozenset(range(len(ALPHABET))))
        if c in ("*", "+", "?"):
            self.fail(f"{c!r} repeats nothing")
        return ("sym", frozenset([self.symbol()]))

    def symbol(self) -> int:
        c = self.peek()
        if c == "\\":
            self.i += 1
            c = self.text[self.i] if self.i < len(self.text) else None
            if c is None:
                self.fail("'\\' at the end, expected a vertex type after it", self.i - 1)
        if c is None or c not in SYMBOL:
            found = "the end" if c is None else repr(c)
            self.fail(f"{found}: expected a vertex type, one of L D G S E")
        self.i += 1
        return SYMBOL[c]

    def cls(self) -> frozenset:
        start = self.i
        self.i += 1
        negate = self.peek() == "^"
        if negate:
            self.i += 1
        members: set[int] = set()
        if self.peek() == "]":
            self.fail("empty character class")
        while self.peek() != "]":
            if self.peek() is None:
                self.fail(f"'[' at column {start + 1} is not closed, expected ']'")
            at = self.i
            a = self.symbol()
            if self.peek() == "-":
                self.i += 1
                b = self.symbol()
                lo, hi = sorted((ALPHABET[a], ALPHABET[b]))
                if ALPHABET[a] > ALPHABET[b]:
                    self.fail(f"range {ALPHABET[a]}-{ALPHABET[b]} is reversed", at)
                members |= {SYMBOL[c] for c in ALPHABET if lo <= c <= hi}
            else:
                members.add(a)
        self.i += 1
        if negate:
            members = set(range(len(ALPHABET))) - members
            if not members:
                self.fail("the class excludes every vertex type", start)
        return frozenset(members)


def parse(text: str):
    """The AST of ``text`` (see the module docstring); raises :class:`LPEError`."""
    if not isinstance(text, str):
        raise LPEError(f"light path expression: expected a string, found {text!r}")
    return _Parser(text).parse()


def reverse_ast(node):
    """The AST of the reversed language (concatenations swapped)."""
    if node[0] == "sym":
        return node
    if node[0] == "cat":
        return ("cat", reverse_ast(node[2]), reverse_ast(node[1]))
    if node[0] == "alt":
        return ("alt", reverse_ast(node[1]), reverse_ast(node[2]))
    return (node[0], reverse_ast(node[1]))


def to_python_regex(text: str) -> str:
    """The expression as a Python ``re`` pattern (for tests): ``.`` becomes ``[LDGSE]``."""
    def emit(n) -> str:
        kind = n[0]
        if kind == "sym":
            chars = "".join(ALPHABET[s] for s in sorted(n[1]))
            return chars if len(chars) == 1 else f"[{chars}]"
        if kind == "cat":
            return emit(n[1]) + emit(n[2])
        if kind == "alt":
            return f"(?:{emit(n[1])}|{emit(n[2])})"
        op = {"star": "*", "plus": "+", "opt": "?"}[kind]
        return f"(?:{emit(n[1])}){op}"

    return emit(parse(text))
