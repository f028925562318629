"""The scene format's grammar: which element may hold which, and what each attribute takes.

One table per element, so that every default, range and allowed child is written down
exactly once (``shared/spec/scene-format.md``); the reader in ``xml_reader`` only walks
these tables. Like pbrt's parameter dictionaries, anything not listed here is an error,
so a misspelt attribute never silently falls back to a default.

Elements are keyed by the *context* they appear in: ``<color>`` inside ``<surface>`` is
limited to [0, 1] and defaults to 0.8 grey, while the same tag inside ``<light>`` takes
any value >= 0 and defaults to white.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from rtref.rendering.options import OPTIONS, Option

# A decimal number as people write it. Python's float() alone would also take "nan",
# "infinity" and "1_000", none of which belongs in a scene file.
_FLOAT_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_INT_RE = re.compile(r"[+-]?\d+")
FLOAT32_MAX = 3.4028234663852886e38


@dataclass(frozen=True)
class Attr:
    """One attribute: how to convert its text and what a valid value looks like.

    ``convert`` returns None for text it rejects; ``expected`` completes the sentence
    "found '...', expected ..." in the error message.
    """

    expected: str
    convert: Callable[[str], Any]
    default: Any = None
    required: bool = False


@dataclass(frozen=True, eq=False)
class Element:
    """One element in one context: its attributes and the children it may hold.

    ``name`` is the canonical tag (``<rotation>`` is filed as ``rotate``), used to spot a
    second occurrence of an element that may appear only once (``many`` False).
    """

    name: str
    attrs: Mapping[str, Attr] = field(default_factory=dict)
    children: Mapping[str, Element] = field(default_factory=dict)
    many: bool = False


# ---- Attribute kinds ----------------------------------------------------------------


def _fmt(x: float) -> str:
    return f"{x:g}"


def real(default: float | None = None, *, ge: float | None = None, gt: float | None = None,
         le: float | None = None, lt: float | None = None, required: bool = False) -> Attr:
    """A finite decimal number, optionally bounded (``ge``: >=, ``gt``: >, ...)."""
    lo, lo_open = (gt, True) if gt is not None else (ge, False)
    hi, hi_open = (lt, True) if lt is not None else (le, False)
    if lo is not None and hi is not None:
        expected = (f"a finite number in {'(' if lo_open else '['}{_fmt(lo)}, "
                    f"{_fmt(hi)}{')' if hi_open else ']'}")
    elif lo is not None:
        expected = f"a finite number {'>' if lo_open else '>='} {_fmt(lo)}"
    elif hi is not None:
        expected = f"a finite number {'<' if hi_open else '<='} {_fmt(hi)}"
    else:
        expected = "a finite number"
    expected += f" (magnitude at most {FLOAT32_MAX:.4g}, the largest float32)"

    def convert(text: str) -> float | None:
        text = text.strip()
        if not _FLOAT_RE.fullmatch(text):
            return None
        value = float(text)
        # "1e999" overflows to inf; past the largest float32 the renderer's arithmetic
        # and the EXR output would make it inf too (radius 1e300 rendered, as infinity).
        if not math.isfinite(value) or abs(value) > FLOAT32_MAX:
            return None
        if lo is not None and (value <= lo if lo_open else value < lo):
            return None
        if hi is not None and (value >= hi if hi_open else value > hi):
            return None
        return value

    return Attr(expected, convert, default, required)


def integer(default: int | None = None, *, ge: int = 0) -> Attr:
    """A whole number written without a decimal point, at least ``ge``."""

    def convert(text: str) -> int | None:
        text = text.strip()
        if not _INT_RE.fullmatch(text):
            return None
        value = int(text)
        return value if value >= ge else None

    return Attr(f"an integer >= {ge}", convert, default)


def choice(*options: str, default: str | None = None) -> Attr:
    """One word out of ``options`` (case-sensitive, as XML is)."""
    expected = "one of " + ", ".join(f"'{o}'" for o in options)
    return Attr(expected, lambda text: text.strip() if text.strip() in options else None,
                default)


def boolean(default: bool) -> Attr:
    """``true`` or ``false`` (as Mitsuba's XML writes them)."""
    words = {"true": True, "false": False}
    return Attr("'true' or 'false'", lambda t: words.get(t.strip()), default)


def text(what: str, *, required: bool = False) -> Attr:
    """A non-empty string, kept verbatim (names are compared exactly)."""
    return Attr(f"a non-empty {what}", lambda t: t if t.strip() else None, None, required)


# ---- Leaves ---------------------------------------------------------------------------


def _vec(name: str, keys: str, attr: Callable[[], Attr]) -> Element:
    return Element(name, {k: attr() for k in keys})


POSITION = _vec("position", "xyz", lambda: real(0.0))
# Rotations are fractions of a full turn; any value is meaningful (3.0 = three turns).
ROTATE = _vec("rotate", "xyz", lambda: real(0.0))
SURFACE_COLOR = _vec("color", "rgb", lambda: real(0.8, ge=0.0, le=1.0))
LIGHT_COLOR = _vec("color", "rgb", lambda: real(1.0, ge=0.0))
BACKGROUND_COLOR = _vec("color", "rgb", lambda: real(0.0, ge=0.0))
EMISSION = _vec("emission", "rgb", lambda: real(0.0, ge=0.0))

_MAP_ATTRS = {
    "file": text("file name", required=True),
    "scalex": real(1.0),
    "scaley": real(1.0),
    "offsetx": real(0.0),
    "offsety": real(0.0),
}
TEXTURE = Element("texture", _MAP_ATTRS)
BUMPMAP = Element("bumpmap", {**_MAP_ATTRS, "height": real(1.0)})

_WEIGHT = {"ge": 0.0, "le": 1.0}
SURFACE = Element(
    "surface",
    {
        "reflection": real(0.0, **_WEIGHT),
        "refractionamount": real(0.0, **_WEIGHT),
        "refraction": real(1.5, gt=0.0),
        "specularamount": real(0.0, **_WEIGHT),
        "specularexp": real(20.0, ge=0.0),
        # Extension: the diffuse lobe as Schlick's 1994 BRDF (rtref.materials.schlick).
        "model": choice("mixture", "schlick", default="mixture"),
        "roughness": real(0.5, gt=0.0, le=1.0),
    },
    {"color": SURFACE_COLOR, "texture": TEXTURE, "bumpmap": BUMPMAP, "emission": EMISSION},
)

# ---- Objects, lights, camera ----------------------------------------------------------

TRANSFORM_CHILDREN = {"position": POSITION, "rotate": ROTATE, "rotation": ROTATE}
_OBJECT_CHILDREN = {"surface": SURFACE, **TRANSFORM_CHILDREN}
_NAME = {"name": text("name")}

SPHERE = Element("sphere", {"radius": real(1.0, gt=0.0), **_NAME}, _OBJECT_CHILDREN, True)
PLANE = Element("plane", dict(_NAME), _OBJECT_CHILDREN, True)
CYLINDER = Element("cylinder", {"radius": real(1.0, gt=0.0), "height": real(1.0, gt=0.0),
                                **_NAME}, _OBJECT_CHILDREN, True)
# Extension: a triangle mesh from a file (rtref.scene.meshes reads it).
MESH = Element("mesh", {"file": text("file name", required=True),
                        "scale": real(1.0, gt=0.0), "smooth": boolean(True), **_NAME},
               _OBJECT_CHILDREN, True)
_CSG_ATTRS = {"left": text("object name", required=True),
              "right": text("object name", required=True), **_NAME}
CSG_OPS = ("union", "intersection", "difference")
CSG = {op: Element(op, _CSG_ATTRS, _OBJECT_CHILDREN, True) for op in CSG_OPS}
OBJECTS = {"sphere": SPHERE, "plane": PLANE, "cylinder": CYLINDER, "mesh": MESH, **CSG}

LIGHT = Element("light", {"int": real(ge=0.0, required=True), **_NAME},
                {"color": LIGHT_COLOR, "position": POSITION}, True)
BACKGROUND = Element("background", {"refraction": real(1.0, gt=0.0)},
                     {"color": BACKGROUND_COLOR})
CAMERA = Element("camera", {"fov": real(45.0, gt=0.0, lt=180.0)}, TRANSFORM_CHILDREN)

# ---- Render settings: the render options' own table ------------------------------------


def _render_attr(option: Option) -> Attr:
    """The ``<render>`` attribute of a render option: its type and bounds, no default (the
    renderer applies its own, :mod:`rtref.rendering.options`)."""
    if option.kind == "int":
        return integer(ge=option.ge)
    if option.kind == "float":
        return real(ge=option.ge, gt=option.gt)
    if option.kind == "choice":
        return choice(*option.choices)
    raise TypeError(f"render option {option.name}: no <render> attribute of kind {option.kind}")


RENDER = Element("render", {o.name: _render_attr(o) for o in OPTIONS if o.scene})

SCENE = Element(
    "scene",
    {},
    {**OBJECTS, "light": LIGHT, "background": BACKGROUND, "camera": CAMERA,
     "render": RENDER},
)
