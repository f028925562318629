"""Triangle meshes from PLY and OBJ files, read with trimesh and checked.

What a ``<mesh>`` element loads (``shared/spec/scene-format.md``, "Objects"): the file's
triangles in the file's own coordinates, counter-clockwise seen from the front, with the
file's per-vertex normals (only where the mesh is ``smooth``) and UVs.

How each format is read:

- **PLY** (ASCII or binary): trimesh's NumPy reader parses the elements
  (``trimesh.exchange.ply.load_ply``); positions, normals (``nx ny nz``) and UVs
  (``u v``, ``s t`` or ``texture_u texture_v``) are taken per vertex as stored, in the
  file's vertex order. trimesh's own face list is not used: it moves triangles ahead of
  quads ahead of larger polygons, and with ``fix_texture`` it re-indexes the vertices.
  Faces are read from the parsed ``vertex_indices`` lists instead and each polygon
  ``(v0, v1, ..., vk)`` becomes the fan ``(v0, v1, v2), (v0, v2, v3), ...`` in place, so
  triangles keep the file's order and winding. Per-face ``texcoord`` lists are not read.
- **OBJ**: ``trimesh.exchange.obj.load_obj`` with ``maintain_order=False``: a position
  used with several ``vt`` or ``vn`` becomes one vertex per distinct (position, UV,
  normal) triple, so every vertex has one UV and one normal, and vertices no face uses
  are dropped; faces keep the file's order within each ``usemtl`` chunk and their
  winding. (trimesh 5.2's ``maintain_order=True`` drops the UVs and normals of such
  files, so it is not used.) trimesh fans a polygon of more than four corners as
  ``(v0, v_i+1, v_i+2)`` and splits a quad into ``(v0, v1, v2), (v2, v3, v0)``, both of
  which keep the winding; quads that trimesh leaves whole are fanned here. Negative
  indices count back from the *last* vertex of the file (exact where faces follow all
  vertices, as exporters write them).

Nothing is merged, repaired or re-oriented. Bad files raise :class:`SceneError` with the
element's location and the file's name.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rtref.scene.description import Mesh
from rtref.scene.errors import SceneError
from rtref.scene.location import Location

__all__ = ["SUFFIXES", "MeshData", "check_mesh", "fan", "mesh_from_arrays", "read_mesh"]

SUFFIXES = (".ply", ".obj")
_UV_NAMES = (("u", "v"), ("s", "t"), ("texture_u", "texture_v"))


@dataclass(frozen=True, eq=False)
class MeshData:
    """A mesh as read, in the file's coordinates (the fields of ``Mesh`` of the same
    names): ``vertices`` (V, 3) float64, ``faces`` (F, 3) int64, ``normals`` (V, 3)
    float64 or None, ``uvs`` (V, 2) float64 or None."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None
    uvs: np.ndarray | None


def fan(polygons) -> np.ndarray:
    """Triangles ``(v0, v_j, v_j+1)``, j = 1 .. k-1, of each polygon ``(v0, .., vk)``, in
    the polygons' order: a (F, k) integer array or a sequence of index arrays. Polygons
    of fewer than three corners give no triangle."""
    arr = np.asarray(polygons) if not isinstance(polygons, np.ndarray) else polygons
    if arr.dtype != object and arr.ndim == 2:
        k = arr.shape[1]
        if k < 3:
            return np.zeros((0, 3), np.int64)
        j = np.arange(1, k - 1)
        tris = np.stack([np.broadcast_to(arr[:, :1], (len(arr), k - 2)),
                         arr[:, j], arr[:, j + 1]], axis=2)
        return tris.reshape(-1, 3).astype(np.int64)
    lists = [np.asarray(p, np.int64).ravel() for p in polygons]
    if not lists:
        return np.zeros((0, 3), np.int64)
    sizes = np.array([len(p) for p in lists], np.int64)
    flat = np.concatenate(lists)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    n_tri = np.maximum(sizes - 2, 0)
    owner = np.repeat(np.arange(len(lists)), n_tri)
    # j = 1 .. k-2 within each polygon: the running index minus the polygon's first.
    first_tri = np.concatenate([[0], np.cumsum(n_tri)[:-1]])
    j = np.arange(int(n_tri.sum())) - first_tri[owner] + 1
    s = starts[owner]
    return np.stack([flat[s], flat[s + j], flat[s + j + 1]], axis=1)


# ---- Readers ------------------------------------------------------------------------


def _fail(what: str, path: Path, where: Location | None, shown: str) -> SceneError:
    return SceneError(f"<mesh> attribute 'file': found '{shown}' ({path}), {what}", where)


def _read_ply(f) -> MeshData:
    from trimesh.exchange.ply import load_ply

    kwargs = load_ply(f, fix_texture=False, skip_materials=True)
    raw = kwargs["metadata"]["_ply_raw"]
    vertex = raw.get("vertex", {}).get("data")
    if vertex is None or "vertices" not in kwargs:
        raise ValueError("no vertex element with x, y, z")
    names = vertex.dtype.names if isinstance(vertex, np.ndarray) else tuple(vertex)

    def column(name: str) -> np.ndarray:
        return np.asarray(vertex[name], np.float64).ravel()

    vertices = np.column_stack([column(c) for c in "xyz"])
    normals = (np.column_stack([column(c) for c in ("nx", "ny", "nz")])
               if {"nx", "ny", "nz"} <= set(names) else None)
    uvs = next((np.column_stack([column(u), column(v)]) for u, v in _UV_NAMES
                if u in names and v in names), None)
    face = raw.get("face", {}).get("data")
    faces = np.zeros((0, 3), np.int64)
    if face is not None:
        fields = face.dtype.names if isinstance(face, np.ndarray) else tuple(face)
        key = next((k for k in ("vertex_indices", "vertex_index") if k in fields), None)
        if key is None:
            raise ValueError(f"the face element has no vertex_indices list (it has "
                             f"{', '.join(fields)})")
        lists = face[key]
        if isinstance(face, np.ndarray) and lists.dtype.names:  # binary: (count, indices)
            lists = lists["f1"]
        faces = fan(lists)
    return MeshData(vertices, faces, normals, uvs)


def _read_obj(f) -> MeshData:
    from trimesh.exchange.obj import load_obj

    with warnings.catch_warnings():
        # trimesh's vertex splitting takes medians over NaN-padded index masks.
        warnings.simplefilter("ignore", RuntimeWarning)
        kwargs = load_obj(f, maintain_order=False, skip_materials=True,
                          group_material=False)
    # One part per usemtl chunk; trimesh collects them last-first.
    parts = list(kwargs.get("geometry", {}).values())[::-1]
    parts = [p for p in parts if p.get("faces") is not None and len(p["faces"])]
    if not parts:
        return MeshData(np.zeros((0, 3)), np.zeros((0, 3), np.int64), None, None)
    vertices, faces, normals, uvs, offset = [], [], [], [], 0
    for p in parts:
        v = np.asarray(p["vertices"], np.float64).reshape(-1, 3)
        faces.append(fan(np.asarray(p["faces"], np.int64)) + offset)
        vertices.append(v)
        n = p.get("vertex_normals")
        normals.append(None if n is None else np.asarray(n, np.float64).reshape(-1, 3))
        visual = p.get("visual")
        uv = getattr(visual, "uv", None) if visual is not None else None
        uvs.append(None if uv is None else np.asarray(uv, np.float64).reshape(-1, 2))
        offset += len(v)
    # A part without normals (or UVs) leaves the whole mesh without: they are per vertex.
    return MeshData(np.concatenate(vertices), np.concatenate(faces),
                    None if any(n is None for n in normals) else np.concatenate(normals),
                    None if any(u is None for u in uvs) else np.concatenate(uvs))


def read_mesh(path: str | Path, *, smooth: bool = True, where: Location | None = None,
              shown: str | None = None) -> MeshData:
    """The mesh in the PLY or OBJ file at ``path``, checked (module docstring).

    Parameters
    ----------
    path
        A ``.ply`` or ``.obj`` file (the suffix decides the format, case-insensitively).
    smooth
        Keep the file's vertex normals (where it has them); False drops them (flat).
    where, shown
        The element's location and the file name as written, for error messages.

    Raises
    ------
    SceneError
        Missing or unreadable file, unsupported suffix, no triangles, NaN or infinite
        values, face indices out of range.
    """
    path = Path(path)
    shown = shown if shown is not None else str(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise _fail(f"expected a mesh file ending in {' or '.join(SUFFIXES)} (found the "
                    f"suffix '{path.suffix}')", path, where, shown)
    if not path.is_file():
        what = "a folder" if path.is_dir() else "no such file"
        raise _fail(f"expected an existing mesh file ({what})", path, where, shown)
    reader = _read_ply if suffix == ".ply" else _read_obj
    try:
        with open(path, "rb") as f:
            mesh = reader(f)
    except OSError as e:
        raise _fail(f"expected a readable file ({e.strerror or e})", path, where,
                    shown) from None
    except Exception as e:  # trimesh raises many kinds of error on malformed files
        if suffix == ".obj" and isinstance(e, IndexError):
            # trimesh's OBJ reader indexes its vertex arrays with the face indices (its
            # PLY reader raises IndexError for a broken header too).
            raise _fail("expected face indices within the file's vertices (a face refers "
                        "to a vertex that does not exist)", path, where, shown) from None
        raise _fail(f"expected a valid {suffix[1:].upper()} file (trimesh could not read "
                    f"it: {type(e).__name__}: {e})", path, where, shown) from None
    return check_mesh(mesh.vertices, mesh.faces, mesh.normals if smooth else None, mesh.uvs,
                      path=path, where=where, shown=shown)


def check_mesh(vertices, faces, normals=None, uvs=None, *, path: Path | None = None,
               where: Location | None = None, shown: str | None = None) -> MeshData:
    """The arrays as ``Mesh`` holds them (float64 and int64, C order), or a
    :class:`SceneError` saying what is wrong with them."""
    path = Path(path) if path is not None else Path("<arrays>")
    shown = shown if shown is not None else str(path)

    def fail(what: str) -> SceneError:
        return _fail(what, path, where, shown)

    v = np.ascontiguousarray(vertices, np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise fail(f"expected vertex positions of shape (V, 3), found {v.shape}")
    if f.size == 0:
        raise fail("expected at least one triangle, found none")
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise fail(f"expected integer faces of shape (F, 3), found {f.dtype} {f.shape}")
    f = np.ascontiguousarray(f, np.int64)
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise fail(f"expected finite vertex coordinates, found {v[i].tolist()} at vertex "
                   f"{i} ({int(bad.sum())} such vertices)")
    out = (f < 0) | (f >= len(v))
    if out.any():
        i = int(np.argmax(out.any(axis=1)))
        raise fail(f"expected face indices in [0, {len(v) - 1}], found {f[i].tolist()} at "
                   f"face {i} ({int(out.any(axis=1).sum())} such faces)")
    n = None if normals is None else np.ascontiguousarray(normals, np.float64)
    if n is not None:
        if n.shape != v.shape:
            raise fail(f"expected one normal per vertex {v.shape}, found {n.shape}")
        length = np.linalg.norm(n, axis=1)
        bad = ~(np.isfinite(length) & (length > 0))
        if bad.any():
            i = int(np.argmax(bad))
            raise fail(f"expected finite, non-zero vertex normals, found {n[i].tolist()} "
                       f"at vertex {i} ({int(bad.sum())} such normals)")
    uv = None if uvs is None else np.ascontiguousarray(uvs, np.float64)
    if uv is not None:
        if uv.shape != (len(v), 2):
            raise fail(f"expected one UV per vertex {(len(v), 2)}, found {uv.shape}")
        bad = ~np.isfinite(uv).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise fail(f"expected finite UVs, found {uv[i].tolist()} at vertex {i}")
    return MeshData(v, f, n, uv)


def mesh_from_arrays(vertices, faces, normals=None, uvs=None, **fields) -> Mesh:
    """A :class:`~rtref.scene.description.Mesh` of the given arrays, checked as a file's
    would be; ``fields`` are its other fields (``smooth=False`` drops ``normals``)."""
    smooth = fields.get("smooth", True)
    data = check_mesh(vertices, faces, normals if smooth else None, uvs,
                      path=fields.get("file"), where=fields.get("location"))
    return Mesh(vertices=data.vertices, faces=data.faces, normals=data.normals,
                uvs=data.uvs, **fields)
