"""Read a Mitsuba 3 scene file (``<scene version="3...">``) into a :class:`Scene`.

Mitsuba's own parser (``mitsuba.parser``) reads the file, so ``<include>``, ``<default>``,
``$param``, ``<ref>`` and versioned plugin names behave exactly as in Mitsuba. Two
passes follow:

1. The parsed nodes: every plugin rtref has no equivalent for is collected with its
   ``file:line:column`` and the load fails with one :class:`SceneError` listing them
   all; every file a node names (``filename``) is checked against the scene's folder.
2. The instantiated objects (Mitsuba's defaults applied): values are read through
   ``mitsuba.traverse`` and the objects' accessors, mapped to the description, checked
   as rtref's own format checks them; what has no exact equivalent is again collected
   into one error, what is close but not equal warns (:class:`SceneWarning`).

What maps, and how exactly, is the README's table "Mitsuba scene files" (one home);
everything else (other shapes, BSDFs, textures, emitters, films, integrators, media,
non-uniform sphere scales, mirroring transforms) is refused. A film crop is a window of
the full film (:class:`rtref.scene.description.FilmCrop`; the image has the crop's
size). Shapes map in :mod:`rtref.scene.mitsuba_shapes`, BSDFs (and ``mask``) in
:mod:`rtref.scene.mitsuba_bsdfs`, textures, bump and normal maps in
:mod:`rtref.scene.mitsuba_textures`.
"""

from __future__ import annotations

import contextlib
import gc
import os
import re
import xml.parsers.expat
from pathlib import Path

import numpy as np

from rtref.scene.description import Scene
from rtref.scene.errors import SceneError
from rtref.scene.location import Location
from rtref.scene.mitsuba_objects import INFINITE_DEPTH, SceneMapper, fail, rotation_turns

__all__ = ["INFINITE_DEPTH", "is_mitsuba", "load", "loads", "mitsuba_scene", "rotation_turns"]

VARIANT = "llvm_ad_rgb"
_ID = "_rtref_node_"  # ids given to the parsed nodes, so objects find their element

# Plugins by object type that pass 1 accepts; their values are checked in pass 2.
_SUPPORTED = {
    "Scene": {"scene"},
    "Shape": {"sphere", "rectangle", "cube", "obj", "ply", "serialized", "disk", "cylinder",
              "shapegroup", "instance"},
    "BSDF": {"diffuse", "conductor", "dielectric", "twosided", "blendbsdf", "bumpmap",
             "plastic", "thindielectric", "roughconductor", "roughdielectric",
             "roughplastic", "mask", "normalmap"},
    "Texture": {"uniform", "srgb", "d65", "bitmap", "checkerboard"},
    "Emitter": {"point", "spot", "directional", "area", "constant", "envmap"},
    "Sensor": {"perspective"},
    "Film": {"hdrfilm"},
    "ReconstructionFilter": None,  # any: box is exact, others warn
    "Sampler": None,  # any: the sample count is what matters
    "Integrator": {"path", "volpath"},
}


class _Root(Exception):
    pass


def is_mitsuba(data: str | bytes) -> bool:
    """Whether the document's root element is ``<scene version="...">`` (rtref's own
    ``<scene>`` takes no attributes, Mitsuba's requires ``version``)."""
    found: list[dict] = []

    def start(tag, attrs):
        found.append({"tag": tag, **attrs})
        raise _Root

    p = xml.parsers.expat.ParserCreate()
    p.StartElementHandler = start
    with contextlib.suppress(_Root, xml.parsers.expat.ExpatError):
        p.Parse(data, True)
    return bool(found) and found[0]["tag"] == "scene" and "version" in found[0]


def load(path: str | os.PathLike[str], *, allow_outside_paths: bool = False) -> Scene:
    """Read the Mitsuba 3 scene file at ``path`` (module docstring); file paths in it
    resolve against its folder and may not leave it unless ``allow_outside_paths``."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{path}: cannot read the scene file (no such file)")
    return _read(lambda mi, c: mi.parser.parse_file(c, str(path)), path.absolute().parent,
                 path, str(path), allow_outside_paths)


def loads(text: str | bytes, base_dir: str | os.PathLike[str] | None = None, *,
          source_name: str = "<string>", allow_outside_paths: bool = False) -> Scene:
    """Read a Mitsuba 3 scene from ``text``; file paths resolve against ``base_dir``
    (default: the current directory)."""
    text = text.decode() if isinstance(text, bytes) else text
    base = (Path(base_dir) if base_dir is not None else Path.cwd()).absolute()
    return _read(lambda mi, c: mi.parser.parse_string(c, text), base, None, source_name,
                 allow_outside_paths)


def mitsuba_scene(path: str | os.PathLike[str], integrator: str, width: int, height: int,
                  max_depth: int, depth: bool = True):
    """Mitsuba's own scene of the file at ``path`` with the film resized to ``width`` x
    ``height`` and its reconstruction filter a box, and Mitsuba's ``integrator`` plugin
    (with ``max_depth`` where ``depth``): returns ``(mitsuba.Scene, mitsuba.Integrator)``
    in the current variant. The box is rtref's own filter (the reader maps any other to
    it, with a warning), and the validation's statistics need pixels that share no
    sample; Mitsuba's default, a Gaussian of radius 2, correlates neighbours, and tile
    variances summed from the pixels' were then too small (Mitsuba's ``path`` against
    itself failed at p 8e-4 on its own documentation's ``matpreview`` scenes)."""
    mi = _mitsuba()
    path = Path(path)
    config = mi.parser.ParserConfig(mi.variant())
    with _resolver(mi, path.absolute().parent):
        try:
            state = mi.parser.parse_file(config, str(path))
            mi.parser.transform_all(config, state)
        except RuntimeError as e:
            raise SceneError(_message(e, str(path))) from None
        films = [n for n in state.nodes if str(n.type).endswith(".Film")]
        if not films:
            raise SceneError(f"{path}: no <film> to render at {width} x {height} (Mitsuba's "
                             "default film is 768 x 576)")
        for n in films:
            _resize_film(n.props, int(width), int(height), str(path))
        filters = [n for n in state.nodes if str(n.type).endswith(".ReconstructionFilter")]
        for n in filters:
            n.props = mi.Properties("box")
        if not filters:  # hdrfilm's default is Gaussian
            for n in films:
                n.props["rfilter"] = mi.load_dict({"type": "box"})
        ms = mi.parser.instantiate(config, state)
    tree = {"type": integrator, **({"max_depth": int(max_depth)} if depth else {})}
    return ms, mi.load_dict(tree)


def _resize_film(props, width: int, height: int, where: str) -> None:
    """Film properties for an image of ``width x height``. A cropped film is scaled as
    a whole, window included (rtref.scene.description.FilmCrop at another size), which
    must keep every size and offset a whole number of pixels."""
    from fractions import Fraction

    W, H = int(props.get("width", 768)), int(props.get("height", 576))
    crop = [int(props.get(k, d)) for k, d in (("crop_width", W), ("crop_height", H),
                                              ("crop_offset_x", 0), ("crop_offset_y", 0))]
    if crop == [W, H, 0, 0]:
        props["width"], props["height"] = width, height
        return
    k = Fraction(width, crop[0])
    scaled = [v * k for v in (W, H, *crop)]
    if Fraction(height, crop[1]) != k or any(v.denominator != 1 for v in scaled):
        raise SceneError(f"{where}: a film crop of {crop[0]} x {crop[1]} at ({crop[2]}, "
                         f"{crop[3]}) of {W} x {H} cannot be rendered at {width} x {height} "
                         "exactly: expected the crop's size times k, with k times the "
                         "film's size and the offsets whole numbers")
    for key, v in zip(("width", "height", "crop_width", "crop_height", "crop_offset_x",
                       "crop_offset_y"), scaled, strict=True):
        props[key] = int(v)


def _read(parse, base: Path, source: Path | None, name: str, allow: bool) -> Scene:
    scene, error = _mapped(parse, base, name, allow, source is not None)
    # The instantiated Mitsuba objects are gone once _mapped returns (and its reference
    # cycles collected): alive, every later Mitsuba render in the process would trace them
    # too, and some (a normal map of a checkerboard) cannot be traced. So a refusal is
    # raised here, where no frame of its traceback holds them.
    gc.collect()
    if error is not None:
        raise SceneError(error)
    scene.source, scene.base_dir = source, base
    return scene


def _mapped(parse, base: Path, name: str, allow: bool, has_file: bool):
    """``(scene, None)``, or ``(None, why)`` where the mapping refused the scene."""
    mi = _mitsuba()
    with _variant(mi), _resolver(mi, base):
        config = mi.parser.ParserConfig(VARIANT)
        config.merge_meshes = False  # one rtref object per Mitsuba shape
        config.merge_equivalent = False
        try:
            state = parse(mi, config)
            mi.parser.transform_all(config, state)
        except RuntimeError as e:
            raise SceneError(_message(e, name)) from None
        nodes = _Nodes(mi, state, base, name, allow, has_file)
        nodes.check()
        for i, node in enumerate(state.nodes):  # (a slice of the list would copy)
            if i > 0:
                node.props.set_id(f"{_ID}{i}")
        try:
            ms = mi.parser.instantiate(config, state)
        except RuntimeError as e:
            raise SceneError(_message(e, name)) from None
        try:
            return SceneMapper(mi, ms, nodes).scene(), None
        except SceneError as e:
            return None, str(e)


def _mitsuba():
    import mitsuba as mi

    if mi.variant() is None:
        mi.set_variant(VARIANT)
    return mi


@contextlib.contextmanager
def _variant(mi):
    if mi.variant() == VARIANT:
        yield
    else:
        with mi.variant_context(VARIANT):
            yield


@contextlib.contextmanager
def _resolver(mi, base: Path):
    old = mi.file_resolver()
    new = mi.FileResolver(old)
    new.prepend(str(base))
    mi.Thread.thread().set_file_resolver(new)
    try:
        yield
    finally:
        mi.Thread.thread().set_file_resolver(old)


def _message(e: RuntimeError, name: str) -> str:
    msg = re.sub(r"^\[[^\]]*\]\s*", "", str(e).strip())
    return msg if name in msg else f"{name}: {msg}"


class _Nodes:
    """The parsed nodes, as they were before instantiation (which consumes them): each
    one's kind, plugin, location, nested nodes and plain properties; and pass 1."""

    def __init__(self, mi, state, base: Path, name: str, allow: bool, from_file: bool):
        self.mi, self.state, self.base, self.name, self.allow = mi, state, base, name, allow
        self.from_file = from_file
        T = mi.Properties.Type
        plain = {T.Bool, T.Integer, T.Float, T.String}
        self.kinds, self.plugins, self.refs, self.props, self.locations = [], [], [], [], []
        for node in state.nodes:
            props = node.props
            self.kinds.append(str(node.type).split(".")[-1])
            self.plugins.append(props.plugin_name())
            self.refs.append({k: props[k].index() for k in props.keys()
                              if props.type(k) == T.ResolvedReference})
            values = {k: props[k] for k in props.keys() if props.type(k) in plain}
            values.update({k: np.array(props[k].matrix, dtype=np.float64)
                           for k in props.keys() if props.type(k) == T.Transform})
            self.props.append(values)
            self.locations.append(self._location(node))

    def _location(self, node) -> Location:
        text = self.mi.parser.file_location(self.state, node)
        m = re.match(r"(.*) \(line (\d+), col (\d+)\)$", text)
        if m is None:
            return Location(self.name)
        file = m.group(1) if self.from_file else self.name
        return Location(file, int(m.group(2)), int(m.group(3)))

    def location(self, index: int | None) -> Location:
        return self.locations[index] if index is not None else Location(self.name)

    def kids(self, index: int | None, kind: str) -> list[int]:
        """The nodes of ``kind`` ("BSDF", "Texture", "Shape") nested in node ``index``."""
        refs = self.refs[index].values() if index is not None else ()
        return [j for j in refs if self.kinds[j] == kind]

    def named(self, index: int | None, name: str) -> int | None:
        """The node that node ``index``'s property ``name`` refers to, if any."""
        return self.refs[index].get(name) if index is not None else None

    def index(self, obj) -> int | None:
        """The node an instantiated object came from (None: a Mitsuba default)."""
        i = obj.id()
        return int(i[len(_ID):]) if i.startswith(_ID) else None

    def tag(self, index: int) -> str:
        kind = {"ReconstructionFilter": "rfilter"}.get(self.kinds[index],
                                                       self.kinds[index].lower())
        return f'<{kind} type="{self.plugins[index]}">'

    def where(self, index: int | None, what: str) -> str:
        if index is None:
            return what
        return f"{self.location(index)}: {self.tag(index)}: {what}"

    def check(self) -> None:
        """Pass 1: one error for every unsupported plugin and every refused path."""
        problems = []
        for i, (kind, plugin, props) in enumerate(
                zip(self.kinds, self.plugins, self.props, strict=True)):
            allowed = _SUPPORTED.get(kind, set())
            if allowed is not None and plugin not in allowed:
                problems.append(self.where(i, "not supported (rtref has no equivalent)"))
            if "filename" in props:
                problems += self.check_path(i, str(props["filename"]))
        for f in self.state.files[1:] if self.from_file else []:
            if not self.inside(Path(str(f))):
                problems.append(f"{self.name}: <include> '{f}' leaves the scene's folder "
                                f"{self.base} (refused unless allow_outside_paths=True)")
        fail(self.name, problems)

    def check_path(self, i: int, raw: str) -> list[str]:
        node = self.state.nodes[i]
        folder = (Path(str(self.state.files[node.file_index])).absolute().parent
                  if self.from_file else self.base)
        rel = Path(os.path.normpath(raw))
        if self.allow or (not rel.is_absolute() and self.inside(folder / rel)):
            return []
        return [self.where(i, f"'filename': found '{raw}', expected a relative path inside "
                              f"the scene's folder {self.base} (paths that are absolute or "
                              "leave it through '..' are refused unless "
                              "allow_outside_paths=True)")]

    def inside(self, path: Path) -> bool:
        full = Path(os.path.normpath(path.absolute()))
        return self.allow or full == self.base or self.base in full.parents
