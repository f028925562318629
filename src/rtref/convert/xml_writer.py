"""The neutral plugin tree as a Mitsuba 3 XML file, with its meshes and images beside it.

``OUT.xml`` refers to ``OUT.<name>.ply`` (binary little-endian PLY: float ``x y z nx ny nz
u v`` per vertex, the normals and UVs only where the mesh has them, ``uchar``/``uint``
index lists; ``face_normals`` where it has no normals) and ``OUT.<name>.exr`` (float32,
channels R, G, B, or Y for a one-channel bump map) by paths relative to its own folder,
where ``mitsuba.load_file`` looks for them. Numbers are written with Python's ``repr``,
which reads back to the same float. The conversion's warnings head the file as a
comment. Needs no Mitsuba (``rtref convert`` works without it). The XML and every file
beside it are written together or not at all (rtref.io.atomic.atomic_paths): an XML
whose folder or name is refused leaves no PLY or EXR behind.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from rtref.convert.plugins import (
    CATEGORY,
    RGB,
    ImageData,
    MeshData,
    Point,
    Transform3,
    Transform4,
)
from rtref.io.atomic import atomic_paths, atomic_write

__all__ = ["write_exr_channels", "write_ply", "write_xml"]


def write_ply(path: Path, mesh: MeshData) -> None:
    """Binary little-endian PLY with positions, normals and UVs (module docstring)."""
    atomic_write(path, _ply(mesh))


def _ply(mesh: MeshData):
    """A function writing ``mesh`` as PLY to the path it is given."""
    names, columns = ["x", "y", "z"], [mesh.positions]
    if mesh.normals is not None:
        names, columns = [*names, "nx", "ny", "nz"], [*columns, mesh.normals]
    if mesh.uvs is not None:
        names, columns = [*names, "u", "v"], [*columns, mesh.uvs]
    header = "\n".join([
        "ply", "format binary_little_endian 1.0", "comment written by rtref convert",
        f"element vertex {mesh.vertex_count}", *[f"property float {c}" for c in names],
        f"element face {mesh.face_count}", "property list uchar uint vertex_indices",
        "end_header"]) + "\n"
    verts = np.concatenate(columns, axis=1).astype("<f4")
    faces = np.zeros(mesh.face_count, dtype=[("n", "u1"), ("i", "<u4", (3,))])
    faces["n"], faces["i"] = 3, mesh.faces

    def write(temp: Path) -> None:
        with open(temp, "wb") as f:
            f.write(header.encode("ascii"))
            f.write(verts.tobytes())
            f.write(faces.tobytes())

    return write


def write_exr_channels(path: Path, pixels: np.ndarray) -> None:
    """Float32 EXR of (H, W, 1) (channel Y) or (H, W, 3) (R, G, B) pixels."""
    atomic_write(path, _exr(pixels))


def _exr(pixels: np.ndarray):
    """A function writing ``pixels`` (see write_exr_channels) to the path it is given."""
    import OpenEXR

    names = "Y" if pixels.shape[2] == 1 else "RGB"
    channels = {c: np.ascontiguousarray(pixels[..., i], np.float32)
                for i, c in enumerate(names)}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}

    def write(temp: Path) -> None:
        with OpenEXR.File(header, channels) as exr:
            exr.write(str(temp))

    return write


def _num(x: float) -> str:
    return repr(float(x))


def _matrix4(v: Transform4 | Transform3) -> np.ndarray:
    """The 4x4 matrix Mitsuba's XML reader should see for ``v``.

    Mitsuba 3.9.1 reads a 9-value ``<matrix>`` into the upper-left 3x3 block of a 4x4,
    but a bitmap takes its 2D ``to_uv`` from rows and columns (0, 1, 3) of that 4x4, so
    a 3x3 affine map [[a, b, tx], [c, d, ty], [0, 0, 1]] written as 9 values loses its
    translation (tx, ty). Written as the 4x4 [[a, b, 0, tx], [c, d, 0, ty], [0, 0, 1, 0],
    [0, 0, 0, 1]] it reads back whole, as ``<scale>``/``<translate>`` would give it.
    """
    m = np.asarray(v.matrix, float)
    if isinstance(v, Transform4):
        return m
    if not np.array_equal(m[2], [0.0, 0.0, 1.0]):
        raise ValueError(f"a 2D texture transform must be affine, got {m.tolist()}")
    out = np.eye(4)
    out[:2, :2], out[:2, 3] = m[:2, :2], m[:2, 2]
    return out


class _Writer:
    def __init__(self, out: Path):
        self.folder, self.stem = out.parent, out.stem
        self.lines: list[str] = []
        # id(MeshData / ImageData) -> (its file, the function that writes it), written
        # with the XML at the end.
        self.files: dict[int, tuple[Path, object]] = {}

    def _file(self, data, suffix: str, write) -> str:
        if id(data) not in self.files:
            self.files[id(data)] = (self.folder / f"{self.stem}.{data.name}{suffix}", write)
        return self.files[id(data)][0].name

    def _line(self, depth: int, text: str) -> None:
        self.lines.append("    " * depth + text)

    def plugin(self, d: dict, depth: int, name: str | None, top: bool = False) -> None:
        kind = d["type"]
        tag = CATEGORY[kind]
        attrs = f" type={quoteattr('ply' if kind == 'mesh' else kind)}"
        if name is not None:
            attrs += f" id={quoteattr(name)}" if top else f" name={quoteattr(name)}"
        self._line(depth, f"<{tag}{attrs}>")
        for key, v in d.items():
            if key == "type":
                continue
            self.value(key, v, depth + 1)
        self._line(depth, f"</{tag}>")

    def value(self, key: str, v, depth: int, top: bool = False) -> None:
        q = quoteattr(key)
        if isinstance(v, dict):
            self.plugin(v, depth, key, top)
        elif isinstance(v, MeshData):
            fname = self._file(v, ".ply", _ply(v))
            self._line(depth, f"<string name=\"filename\" value={quoteattr(fname)}/>")
            # Mitsuba computes smooth normals for a PLY without them unless told not to.
            flat = "true" if v.normals is None else "false"
            self._line(depth, f"<boolean name=\"face_normals\" value=\"{flat}\"/>")
        elif isinstance(v, ImageData):
            fname = self._file(v, ".exr", _exr(v.pixels))
            self._line(depth, f"<string name=\"filename\" value={quoteattr(fname)}/>")
        elif isinstance(v, RGB):
            self._line(depth, f"<rgb name={q} value=\"{', '.join(map(_num, v.value))}\"/>")
        elif isinstance(v, Point):
            x, y, z = map(_num, v.value)
            self._line(depth, f"<point name={q} x=\"{x}\" y=\"{y}\" z=\"{z}\"/>")
        elif isinstance(v, Transform4 | Transform3):
            values = " ".join(map(_num, _matrix4(v).ravel()))
            self._line(depth, f"<transform name={q}><matrix value=\"{values}\"/></transform>")
        elif isinstance(v, bool):
            self._line(depth, f"<boolean name={q} value=\"{'true' if v else 'false'}\"/>")
        elif isinstance(v, int):
            self._line(depth, f"<integer name={q} value=\"{v}\"/>")
        elif isinstance(v, float):
            self._line(depth, f"<float name={q} value=\"{_num(v)}\"/>")
        elif isinstance(v, str):
            self._line(depth, f"<string name={q} value={quoteattr(v)}/>")
        else:  # pragma: no cover - the converter emits only the types above
            raise TypeError(f"cannot write {key!r} = {v!r} as Mitsuba XML")


def _comment(text: str) -> str:
    # "--" may not appear inside an XML comment.
    return text.replace("--", "- -")


def write_xml(tree: dict, out_path, warnings: list[str], plugins=()) -> list[Path]:
    """Write ``tree`` to ``out_path`` (module docstring); returns every path written."""
    out = Path(out_path)
    w = _Writer(out)
    w.lines.append('<?xml version="1.0" encoding="utf-8"?>')
    if warnings:
        w.lines.append("<!-- Converted by rtref; not exact:")
        w.lines += [f"     - {_comment(m)}" for m in warnings]
        w.lines.append("-->")
    else:
        w.lines.append("<!-- Converted by rtref; exact (renders the same image within "
                       "noise). -->")
    if plugins:
        w.lines.append(f"<!-- Uses the Python BSDFs {', '.join(plugins)}: call "
                       "rtref.convert.mitsuba_plugins.register() before "
                       "mitsuba.load_file. -->")
    w.lines.append('<scene version="3.0.0">')
    for key, v in tree.items():
        if key != "type":
            w.value(key, v, 1, top=True)
    w.lines.append("</scene>")
    text = "\n".join(w.lines) + "\n"

    files = [*w.files.values(), (out, lambda temp: temp.write_text(text, encoding="utf-8"))]
    with atomic_paths(*(path for path, _ in files)) as temps:
        for (_, write), temp in zip(files, temps, strict=True):
            write(temp)
    return [path for path, _ in files]
