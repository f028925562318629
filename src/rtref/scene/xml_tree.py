"""Pass 1 of the XML reader: expat to a tree in which every element is allowed.

expat is used directly (not ElementTree) because every error must name the line *and*
column of the element at fault. Checking each element against the grammar in ``schema``
while the tree grows means the tree can never be deeper than that grammar, and a second
``<camera>`` or a misspelt tag is refused at its own position. DOCTYPEs are refused, so
no entity is ever declared and entity expansion cannot blow up memory.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any
from xml.parsers import expat

from rtref.scene import schema
from rtref.scene.errors import SceneError, show
from rtref.scene.location import Location


@dataclass(eq=False)
class Node:
    """One element: its tag, its grammar entry, raw attributes and where it starts."""

    tag: str
    spec: schema.Element
    attrs: dict[str, str]
    loc: Location
    children: list[Node] = field(default_factory=list)

    def child(self, spec: schema.Element) -> Node | None:
        """The child filed under ``spec`` (at most one, the parser made sure)."""
        return next((c for c in self.children if c.spec is spec), None)


def parse(data: str | bytes, file: str) -> Node:
    """Parse ``data`` with expat into a tree whose every element is allowed where it is."""
    parser = expat.ParserCreate()
    stack: list[Node] = []
    roots: list[Node] = []

    def here() -> Location:
        # expat counts columns from 0 and, in a start handler, points at the '<'.
        return Location(file, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)

    def start(tag: str, attrs: dict[str, str]) -> None:
        loc = here()
        if not stack:
            if tag != "scene":
                raise SceneError(f"<{tag}>: found <{tag}> as the document's root element, "
                                 "expected <scene>", loc)
            node = Node(tag, schema.SCENE, attrs, loc)
            roots.append(node)
        else:
            parent = stack[-1]
            spec = parent.spec.children.get(tag)
            if spec is None:
                allowed = ", ".join(f"<{t}>" for t in parent.spec.children) or "none"
                raise SceneError(f"<{parent.tag}>: found child element <{tag}>, expected one "
                                 f"of {allowed}", loc)
            if not spec.many:
                first = parent.child(spec)
                if first is not None:
                    # Synonyms (<rotate>, <rotation>) share one slot; name them all.
                    tags = " or ".join(f"<{t}>" for t, s in parent.spec.children.items()
                                       if s is spec)
                    raise SceneError(f"<{parent.tag}>: found <{tag}> after <{first.tag}> at "
                                     f"{first.loc}, expected at most one {tags}", loc)
            node = Node(tag, spec, attrs, loc)
            parent.children.append(node)
        stack.append(node)

    def end(tag: str) -> None:
        stack.pop()

    def characters(data: str) -> None:
        if stack and data.strip():
            raise SceneError(f"<{stack[-1].tag}>: found text '{show(data.strip())}', "
                             "expected only child elements (values go in attributes)", here())

    def refuse_dtd(*_: Any) -> None:
        # Refusing the DOCTYPE before its internal subset is read means no entity is ever
        # declared, so "billion laughs" style expansion cannot happen.
        raise SceneError("found a <!DOCTYPE> or entity declaration, expected none (rtref "
                         "scene files have no DTD and entities are not expanded)", here())

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = characters
    parser.StartDoctypeDeclHandler = refuse_dtd
    parser.EntityDeclHandler = refuse_dtd
    try:
        parser.Parse(data, True)
    except expat.ExpatError as e:
        reason = expat.ErrorString(e.code)
        unclosed = reason in (expat.errors.XML_ERROR_TAG_MISMATCH,
                              expat.errors.XML_ERROR_NO_ELEMENTS)
        if unclosed and stack:
            # The innermost open element is what the author most likely forgot to close.
            expected = f"</{stack[-1].tag}> to close <{stack[-1].tag}> at {stack[-1].loc}"
        else:
            expected = "well-formed XML"
        loc = Location(file, e.lineno, e.offset + 1)
        raise SceneError(f"malformed XML: {reason}; expected {expected}", loc) from None
    return roots[0]
