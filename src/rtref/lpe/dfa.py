"""Light path expressions (Heckbert 1990; the report's 6.1 and appendix C), compiled to
minimal DFAs.

Vertex types, the alphabet: ``L`` a light (point light, emitting surface, environment),
``D`` a diffuse (Lambert) vertex, ``G`` a glossy one (normalised Phong, Schlick's BRDF,
Mitsuba's rough conductor and rough dielectric, reflected or transmitted), ``S`` a
specular one (mirror, dielectric), ``E`` the eye. ``G`` is its own type: ``D``
does not match a glossy vertex (write ``[DG]`` for "any smooth vertex"). A path is written
from the light to the eye, ``L ... E``, and an expression must match the whole path.

The grammar is appendix C's (BNF)::

    re         := branch { '|' branch }
    branch     := expression { expression }
    expression := term [ '?' | '+' | '*' ]
    term       := label | '(' re ')'
    label      := symbol | '.' | '[' [ '^' ] range { range } ']'
    range      := symbol [ '-' symbol ]
    symbol     := one of L D G S E | '\\' symbol

``.`` is any vertex type, ``[^...]`` the types not listed, ``A-B`` the types from ``A``
to ``B`` in ASCII order (``[D-L]`` is ``D E G L``). Blanks are ignored. As in appendix
C's BNF, one postfix operator per term (``(D*)+``, not ``D*+``). Errors raise
:class:`LPEError` with the column (1-based) where the expression went wrong.

Compilation: Thompson's construction (NFA with epsilon moves), the subset construction,
then Moore's partition refinement to the minimal complete DFA; its one dead state (no
accepting state reachable) is named, so that a path in it can end early. Integrators
trace paths from the camera and run the DFA of the *reversed* expression (``E`` first);
photons run the forward DFA (``L`` first); :func:`join_table` combines the two.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from rtref.lpe.grammar import (
    ALPHABET,
    SYMBOL,
    parse,
    reverse_ast,
)

# ---- Thompson's construction ----

def _thompson(node):
    """NFA as (edges: list of dict symbol -> set of states, eps: list of sets, start,
    accept)."""
    edges: list[dict[int, set[int]]] = []
    eps: list[set[int]] = []

    def new() -> int:
        edges.append({})
        eps.append(set())
        return len(edges) - 1

    def build(n) -> tuple[int, int]:
        kind = n[0]
        if kind == "sym":
            a, b = new(), new()
            for s in n[1]:
                edges[a].setdefault(s, set()).add(b)
            return a, b
        if kind == "cat":
            a1, b1 = build(n[1])
            a2, b2 = build(n[2])
            eps[b1].add(a2)
            return a1, b2
        if kind == "alt":
            a, b = new(), new()
            for sub in (n[1], n[2]):
                sa, sb = build(sub)
                eps[a].add(sa)
                eps[sb].add(b)
            return a, b
        sa, sb = build(n[1])
        a, b = new(), new()
        eps[a].add(sa)
        eps[sb].add(b)
        if kind in ("star", "opt"):
            eps[a].add(b)
        if kind in ("star", "plus"):
            eps[sb].add(sa)
        return a, b

    start, accept = build(node)
    return edges, eps, start, accept


def _closure(states, eps) -> frozenset:
    out, todo = set(states), list(states)
    while todo:
        for t in eps[todo.pop()]:
            if t not in out:
                out.add(t)
                todo.append(t)
    return frozenset(out)


@dataclass(frozen=True)
class DFA:
    """A complete DFA over :data:`ALPHABET`: ``trans[state][symbol]``, ``start``,
    ``accept`` (a frozenset), and ``dead`` (the state no acceptance is reachable from, or
    -1 where there is none)."""

    trans: tuple[tuple[int, ...], ...]
    start: int
    accept: frozenset
    dead: int

    @property
    def size(self) -> int:
        return len(self.trans)

    def run(self, word: str, state: int | None = None) -> int:
        q = self.start if state is None else state
        for c in word:
            q = self.trans[q][SYMBOL[c]]
        return q

    def matches(self, word: str) -> bool:
        return self.run(word) in self.accept

    @cached_property
    def reachable(self) -> frozenset:
        seen, todo = {self.start}, [self.start]
        while todo:
            for t in self.trans[todo.pop()]:
                if t not in seen:
                    seen.add(t)
                    todo.append(t)
        return frozenset(seen)

    def live(self, q: int) -> bool:
        return q != self.dead

    def shortest_words(self) -> dict[int, str]:
        """A shortest word reaching each reachable state (breadth first)."""
        words, todo = {self.start: ""}, [self.start]
        while todo:
            nxt = []
            for q in todo:
                for s, t in enumerate(self.trans[q]):
                    if t not in words:
                        words[t] = words[q] + ALPHABET[s]
                        nxt.append(t)
            todo = nxt
        return words

    def uses(self, symbol: str) -> bool:
        """Whether some reachable live state moves on ``symbol`` to a live state."""
        s = SYMBOL[symbol]
        return any(self.trans[q][s] != self.dead for q in self.reachable if q != self.dead)

    def same_moves(self, a: str, b: str) -> bool:
        """Whether symbols ``a`` and ``b`` move every reachable state alike."""
        i, j = SYMBOL[a], SYMBOL[b]
        return all(self.trans[q][i] == self.trans[q][j] for q in self.reachable)

    def empty(self) -> bool:
        return not (self.reachable & self.accept)

    def longest(self) -> int | None:
        """Length of the longest accepted word, or None where it is unbounded."""
        live = [q for q in self.reachable if q != self.dead]
        memo: dict[int, int] = {}
        on_stack: set[int] = set()

        def depth(q) -> int:  # longest path from q to acceptance (-1: none)
            if q in memo:
                return memo[q]
            if q in on_stack:
                raise _Cycle
            on_stack.add(q)
            best = 0 if q in self.accept else -1
            for t in self.trans[q]:
                if t != self.dead:
                    d = depth(t)
                    if d >= 0:
                        best = max(best, d + 1)
            on_stack.discard(q)
            memo[q] = best
            return best

        try:
            return max(depth(self.start), 0) if live else 0
        except _Cycle:
            return None


class _Cycle(Exception):
    pass


def _determinise(edges, eps, start, accept) -> DFA:
    first = _closure({start}, eps)
    index = {first: 0}
    sets, trans = [first], []
    k = 0
    while k < len(sets):
        row = []
        for s in range(len(ALPHABET)):
            moved = set()
            for q in sets[k]:
                moved |= edges[q].get(s, set())
            t = _closure(moved, eps)
            if t not in index:
                index[t] = len(sets)
                sets.append(t)
            row.append(index[t])
        trans.append(row)
        k += 1
    acc = frozenset(i for i, st in enumerate(sets) if accept in st)
    return _minimise(trans, 0, acc)


def _minimise(trans, start, accept) -> DFA:
    """Moore's partition refinement over the reachable states, then renumbering so that
    the start state is 0 (breadth-first order: the same expression, the same tables)."""
    n = len(trans)
    block = [1 if q in accept else 0 for q in range(n)]
    while True:
        sig = [(block[q], *[block[t] for t in trans[q]]) for q in range(n)]
        ids: dict = {}
        new = [ids.setdefault(s, len(ids)) for s in sig]
        if len(ids) == len(set(block)):
            break
        block = new
    # Renumber breadth first from the start block.
    order = {block[start]: 0}
    todo = [start]
    rep = {block[start]: start}
    while todo:
        nxt = []
        for q in todo:
            for t in trans[q]:
                if block[t] not in order:
                    order[block[t]] = len(order)
                    rep[block[t]] = t
                    nxt.append(t)
        todo = nxt
    m = [None] * len(order)
    for b, i in order.items():
        m[i] = tuple(order[block[t]] for t in trans[rep[b]])
    acc = frozenset(order[block[q]] for q in accept if block[q] in order)
    # The dead state: a non-accepting state whose every move returns to itself.
    dead = next((i for i, row in enumerate(m)
                 if i not in acc and all(t == i for t in row)), -1)
    return DFA(tuple(m), 0, acc, dead)


def compile_ast(node) -> DFA:
    return _determinise(*_thompson(node))


@dataclass(frozen=True)
class LPE:
    """A parsed expression with its forward and reversed DFAs."""

    text: str
    forward: DFA  # reads L ... E
    reverse: DFA  # reads E ... L

    def matches(self, path: str) -> bool:
        return self.forward.matches(path)


def compile_lpe(text: str) -> LPE:
    """Parse and compile ``text``; raises :class:`LPEError` (a SceneError)."""
    ast = parse(text)
    return LPE(text, compile_ast(ast), compile_ast(reverse_ast(ast)))


def join_table(fwd: DFA, rev: DFA) -> list[list[bool]]:
    """``T[p][q]``: whether a light subpath ``u`` (forward DFA in state ``p`` after
    reading ``u``) and an eye subpath ``v`` (reversed DFA in state ``q`` after reading
    ``v`` from ``E``) form an accepted path ``u + reversed(v)``.

    Well defined: in a minimal DFA two words reach the same state iff they have the same
    continuations, so acceptance of ``u + reversed(v)`` depends on ``u`` only through
    ``p`` (forward) and on ``v`` only through ``q`` (the reversed DFA reads ``v`` first,
    so its states classify ``reversed(v)`` by the prefixes that complete it). Hence any
    word ``w_q`` reaching ``q`` decides the row: ``T[p][q] = fwd.run(reversed(w_q), p) in
    accept``. States not reachable get False.
    """
    words = rev.shortest_words()
    table = [[False] * rev.size for _ in range(fwd.size)]
    for q, w in words.items():
        tail = w[::-1]
        for p in range(fwd.size):
            table[p][q] = fwd.run(tail, p) in fwd.accept
    return table


def intersect_empty(a: DFA, b: DFA) -> bool:
    """Whether no word is accepted by both (a product-automaton search)."""
    seen, todo = {(a.start, b.start)}, [(a.start, b.start)]
    while todo:
        p, q = todo.pop()
        if p in a.accept and q in b.accept:
            return False
        for s in range(len(ALPHABET)):
            t = (a.trans[p][s], b.trans[q][s])
            if t not in seen:
                seen.add(t)
                todo.append(t)
    return True
