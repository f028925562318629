"""``<mesh>``: PLY and OBJ files read as the file says, bad files refused, meshes placed.

Files are written here by an independent writer (``scenes/make_meshes.write_ply``, or
OBJ text by hand) and the arrays compared with what was written; OBJ corners are
compared with a hand parse of the same text. What would make each test fail is in its
docstring.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import rtref
from rtref.device.effects import analyse
from rtref.scene import SceneError, loads
from rtref.scene.description import CSG, Camera, Mesh, Scene, Sphere, Transform
from rtref.scene.flatten import flatten
from rtref.scene.meshes import fan, mesh_from_arrays, read_mesh
from rtref.scene.surface import ImageMap, Surface

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scenes"))
import make_meshes  # noqa: E402

RNG = np.random.default_rng(7)


def _random_mesh(nv=9, nf=11):
    v = RNG.normal(size=(nv, 3)).astype(np.float32).astype(np.float64)
    f = RNG.integers(0, nv, size=(nf, 3))
    n = RNG.normal(size=(nv, 3)).astype(np.float32).astype(np.float64)
    uv = RNG.random(size=(nv, 2)).astype(np.float32).astype(np.float64)
    return v, f, n, uv


def _scene_xml(body: str) -> str:
    return f'<scene><camera/><light int="1"/>{body}</scene>'


# ---- PLY ------------------------------------------------------------------------------


@pytest.mark.parametrize("binary", [True, False])
def test_ply_arrays_are_the_files(tmp_path, binary):
    """Positions, faces (order and winding), normals and UVs equal what was written,
    vertex order kept (fails if trimesh's re-indexing for UVs, its reordered face list or
    a merge of vertices were used). Vertex 0 is used by no face and is still there."""
    v, f, n, uv = _random_mesh()
    f = f[(f != 0).all(axis=1)]
    path = tmp_path / "m.ply"
    make_meshes.write_ply(path, v, f, normals=n, uvs=uv, binary=binary)
    m = read_mesh(path)
    assert m.vertices.dtype == np.float64 and m.faces.dtype == np.int64
    np.testing.assert_array_equal(m.vertices, v)
    np.testing.assert_array_equal(m.faces, f)
    np.testing.assert_array_equal(m.normals, n)
    np.testing.assert_array_equal(m.uvs, uv)
    assert read_mesh(path, smooth=False).normals is None


def _ascii_ply(path: Path, props: list[str], rows: list[str], faces: list[str]) -> Path:
    header = ["ply", "format ascii 1.0", f"element vertex {len(rows)}",
              *[f"property float {p}" for p in props], f"element face {len(faces)}",
              "property list uchar int vertex_indices", "end_header"]
    path.write_text("\n".join(header + rows + faces) + "\n")
    return path


def test_ply_polygons_become_fans_in_file_order(tmp_path):
    """A quad, a triangle and a pentagon give the fans (v0, vj, vj+1) in the file's
    order (trimesh's own triangulation puts triangles first: this fails with it)."""
    rows = [f"{i} {i * i % 5} 0" for i in range(6)]
    path = _ascii_ply(tmp_path / "p.ply", list("xyz"), rows,
                      ["4 0 1 2 3", "3 1 4 2", "5 1 4 5 2 0"])
    expected = [[0, 1, 2], [0, 2, 3], [1, 4, 2], [1, 4, 5], [1, 5, 2], [1, 2, 0]]
    assert read_mesh(path).faces.tolist() == expected
    assert fan(np.array([[0, 1, 2, 3]])).tolist() == [[0, 1, 2], [0, 2, 3]]


@pytest.mark.parametrize("names", [("u", "v"), ("s", "t"), ("texture_u", "texture_v")])
def test_ply_uv_names(tmp_path, names):
    """Each of the spec's PLY UV names is read (fails if one is not looked for)."""
    rows = ["0 0 0 0.1 0.2", "1 0 0 0.3 0.4", "0 1 0 0.5 0.6"]
    path = _ascii_ply(tmp_path / "uv.ply", ["x", "y", "z", *names], rows, ["3 0 1 2"])
    np.testing.assert_allclose(read_mesh(path).uvs, [[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]],
                               rtol=1e-7)


def test_ply_without_normals_or_uvs(tmp_path):
    rows = ["0 0 0", "1 0 0", "0 1 0"]
    m = read_mesh(_ascii_ply(tmp_path / "bare.ply", list("xyz"), rows, ["3 0 1 2"]))
    assert m.normals is None and m.uvs is None and m.faces.tolist() == [[0, 1, 2]]


# ---- OBJ ------------------------------------------------------------------------------


def _hand_parse(text: str):
    """Each triangle's corners as (position, uv, normal) from the OBJ text, fanned."""
    v, vt, vn, tris = [], [], [], []
    for line in text.splitlines():
        w = line.split()
        if not w or w[0].startswith("#"):
            continue
        if w[0] == "v":
            v.append([float(x) for x in w[1:4]])
        elif w[0] == "vt":
            vt.append([float(x) for x in w[1:3]])
        elif w[0] == "vn":
            vn.append([float(x) for x in w[1:4]])
        elif w[0] == "f":
            refs = [[int(i) - 1 if i else None for i in c.split("/")] + [None] * 2
                    for c in w[1:]]
            corners = [(v[r[0]], vt[r[1]] if r[1] is not None else None,
                        vn[r[2]] if r[2] is not None else None) for r in refs]
            tris += [(corners[0], corners[j], corners[j + 1]) for j in range(1, len(refs) - 1)]
    return tris


def _corners(m):
    return [[(m.vertices[i].tolist(), None if m.uvs is None else m.uvs[i].tolist(),
              None if m.normals is None else m.normals[i].tolist()) for i in tri]
            for tri in m.faces]


def test_obj_cube_with_split_uvs(tmp_path):
    """The box of the mesh Cornell box: 8 positions used with 4 UVs and 6 normals give 24
    vertices and 12 triangles whose every corner has the file's position, UV and normal,
    counter-clockwise from outside (fails if vertices are merged by position, as
    ``maintain_order=True`` does, or UVs dropped)."""
    path = tmp_path / "box.obj"
    path.write_text(make_meshes.CUBE_OBJ)
    m = read_mesh(path)
    assert m.faces.shape == (12, 3) and len(m.vertices) == 24
    expected = _hand_parse(make_meshes.CUBE_OBJ)
    got = _corners(m)
    # The cube's quads may be split along either diagonal: compare the sets of corners
    # of each face's pair of triangles, and check the winding of every triangle.
    assert sorted(map(str, sum(got, []))) == sorted(map(str, sum(map(list, expected), [])))
    v, f = m.vertices, m.faces
    normal = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert (np.einsum("ij,ij->i", normal, v[f].mean(axis=1)) > 0).all()
    assert read_mesh(path, smooth=False).normals is None


def test_obj_faces_keep_the_file_order_across_materials(tmp_path):
    """Triangles come in the file's order with their winding, across ``usemtl`` chunks
    (trimesh collects the chunks last-first: fails if they are not turned back)."""
    text = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
            "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n"
            "f 1/1 2/2 3/3\nusemtl a\nf 2/5 5/2 6/3\nusemtl b\nf 3/4 6/5 4/1 1/2\n")
    path = tmp_path / "order.obj"
    path.write_text(text)
    got = _corners(read_mesh(path))
    expected = [[tuple(c) for c in tri] for tri in _hand_parse(text)]
    assert [[tuple(c) for c in tri] for tri in got] == expected


# ---- Bad files ------------------------------------------------------------------------


def _load_error(tmp_path, body: str) -> str:
    with pytest.raises(SceneError) as e:
        loads(_scene_xml(body), base_dir=tmp_path, source_name="s.xml")
    return str(e.value)


def _tri_ply(tmp_path, name="t.ply", rows=("0 0 0", "1 0 0", "0 1 0"), faces=("3 0 1 2",)):
    return _ascii_ply(tmp_path / name, list("xyz"), list(rows), list(faces))


@pytest.mark.parametrize("case, expected", [
    ("missing", "no such file"),
    ("folder", "a folder"),
    ("suffix", "ending in .ply or .obj"),
    ("garbage", "expected a valid PLY file"),
    ("no-faces", "at least one triangle"),
    ("nan", "finite vertex coordinates"),
    ("index", "face indices in [0, 2]"),
    ("negative", "face indices in [0, 2]"),
    ("obj-index", "face indices within the file's vertices"),
    ("obj-empty", "at least one triangle"),
    ("outside", "relative path inside the scene's folder"),
])
def test_bad_mesh_files(tmp_path, case, expected):
    """Every bad file is a SceneError naming the element's place, the file and what was
    wrong (fails if any of these loads, or says something else)."""
    name = {"missing": "nope.ply", "folder": "dir.ply", "suffix": "m.stl",
            "garbage": "g.ply", "obj-index": "i.obj", "obj-empty": "e.obj",
            "outside": "../t.ply"}.get(case, "t.ply")
    if case == "folder":
        (tmp_path / name).mkdir()
    elif case == "suffix":
        (tmp_path / name).write_text("solid x\nendsolid x\n")
    elif case == "garbage":
        (tmp_path / name).write_bytes(b"ply\nformat binary_little_endian 1.0\nnonsense\n")
    elif case == "no-faces":
        _tri_ply(tmp_path, faces=())
    elif case == "nan":
        _tri_ply(tmp_path, rows=("0 0 0", "nan 0 0", "0 1 0"))
    elif case == "index":
        _tri_ply(tmp_path, faces=("3 0 1 3",))
    elif case == "negative":
        _tri_ply(tmp_path, faces=("3 0 -5 2",))
    elif case == "obj-index":
        (tmp_path / name).write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    elif case == "obj-empty":
        (tmp_path / name).write_text("v 0 0 0\nv 1 0 0\n")
    msg = _load_error(tmp_path, f'<mesh file="{name}"/>')
    assert msg.startswith("s.xml:1:"), msg
    assert name in msg and expected in msg, msg


def test_bad_mesh_attributes(tmp_path):
    _tri_ply(tmp_path)
    assert "expected a finite number > 0" in _load_error(tmp_path,
                                                         '<mesh file="t.ply" scale="0"/>')
    assert "'true' or 'false'" in _load_error(tmp_path, '<mesh file="t.ply" smooth="yes"/>')
    assert "missing" in _load_error(tmp_path, "<mesh/>")


def test_texture_or_bumpmap_on_a_mesh_without_uvs(tmp_path):
    """A texture or bump map on a mesh without UVs is an error at the map's place, in
    the reader and in the effects analysis of a scene built in Python (fails if either
    check is removed)."""
    _tri_ply(tmp_path)
    tex = ROOT / "scenes" / "textures" / "checker.png"
    (tmp_path / "c.png").write_bytes(tex.read_bytes())
    for tag in ("texture", "bumpmap"):
        msg = _load_error(tmp_path, f'<mesh file="t.ply"><surface><{tag} file="c.png"/>'
                          "</surface></mesh>")
        assert f"<{tag}> on <mesh> 't.ply'" in msg and "without per-vertex UVs" in msg
    mesh = read_mesh(tmp_path / "t.ply")
    texture = ImageMap(file=Path("c.png"), pixels=np.zeros((2, 2, 3), np.float32))
    scene = Scene(objects=[Mesh(vertices=mesh.vertices, faces=mesh.faces,
                                surface=Surface(texture=texture))], camera=Camera())
    with pytest.raises(SceneError, match="mesh without UVs"):
        analyse(scene)


def test_a_mesh_is_not_a_csg_operand(tmp_path):
    """Refused in the file (with the attribute) and in a scene built in Python."""
    _tri_ply(tmp_path)
    msg = _load_error(tmp_path, '<mesh file="t.ply" name="m"/><sphere name="s"/>'
                      '<union left="s" right="m"/>')
    assert "<union> attribute 'right': found 'm', a <mesh>" in msg
    mesh = read_mesh(tmp_path / "t.ply")
    m = Mesh(vertices=mesh.vertices, faces=mesh.faces, name="m")
    s = Sphere(name="s")
    scene = Scene(objects=[s, m, CSG(op="union", left="s", right="m", left_obj=s,
                                     right_obj=m)], camera=Camera())
    with pytest.raises(SceneError, match="cannot be a CSG operand"):
        flatten(scene)


def test_mesh_from_arrays_checks_them():
    with pytest.raises(SceneError, match="face indices"):
        mesh_from_arrays(np.zeros((3, 3)), [[0, 1, 3]])
    with pytest.raises(SceneError, match="non-zero vertex normals"):
        mesh_from_arrays(np.eye(3), [[0, 1, 2]], normals=np.zeros((3, 3)))
    m = mesh_from_arrays(np.eye(3), [[0, 1, 2]], normals=np.eye(3), smooth=False)
    assert m.normals is None and m.faces.dtype == np.int64


# ---- Placement ------------------------------------------------------------------------


def test_mesh_is_placed_with_its_bounds(tmp_path):
    """``scale`` before the rotation, then the position: world vertices equal the 4x4
    matrix product with a scaling (fails if the scale is applied after rotating around
    another point, or dropped); the scene's bounding sphere holds every world vertex and
    touches the farthest box corner; effects count the triangles."""
    v, f, n, uv = _random_mesh(40, 30)
    make_meshes.write_ply(tmp_path / "r.ply", v, f, normals=n, uvs=uv)
    scene = loads(_scene_xml('<mesh file="r.ply" scale="2.5" name="r"><position x="3" y="-1"'
                             ' z="7"/><rotate x="0.1" y="0.3" z="-0.2"/></mesh>'),
                  base_dir=tmp_path)
    flat = flatten(scene)
    (p,) = flat.primitives
    assert p.kind == "mesh" and isinstance(p.obj, Mesh)
    m = Transform(position=(3, -1, 7), rotate=(0.1, 0.3, -0.2)).matrix() @ np.diag(
        [2.5, 2.5, 2.5, 1])
    expected = (np.c_[v, np.ones(len(v))] @ m.T)[:, :3]
    np.testing.assert_allclose(p.world_vertices, expected, rtol=0, atol=1e-12)
    centre, radius = flat.bounds
    assert (np.linalg.norm(p.world_vertices - centre, axis=1) <= radius + 1e-12).all()
    lo, hi = p.mesh_bounds
    np.testing.assert_array_equal(lo, p.world_vertices.min(0))
    np.testing.assert_array_equal(hi, p.world_vertices.max(0))
    assert analyse(scene, flat).shapes == (("mesh", len(f)),)


# ---- Shipped scenes and the generator -------------------------------------------------


def test_displaced_sphere_is_closed_and_faces_out():
    """Every directed edge once and its reverse once (closed, consistently wound), the
    signed volume positive (outward) and Euler characteristic 2 (fails for a seam left
    open at the cube's edges or a face flipped)."""
    v, f, n = make_meshes.displaced_sphere(7, amplitude=0.1)
    assert len(f) == 12 * 49
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    directed = {tuple(x) for x in e.tolist()}
    assert len(directed) == len(e) and all((b, a) in directed for a, b in directed)
    volume = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6
    assert volume > 0
    assert len(v) - len(e) // 2 + len(f) == 2
    assert make_meshes.sphere_n(10**6) == 289


def test_shipped_mesh_scenes_are_what_the_script_writes(tmp_path):
    """scenes/meshes is the script's output (fails if one was edited by hand or the
    script changed without re-running it), and each scene loads."""
    written = make_meshes.write_scenes(tmp_path)
    for path in written:
        assert path.read_bytes() == (ROOT / "scenes" / "meshes" / path.name).read_bytes(), path
    for name in ("cornell-mesh", "emitting-mesh"):
        scene = rtref.load(ROOT / "scenes" / "meshes" / f"{name}.xml")
        fx = analyse(scene)
        assert fx.emitters and dict(fx.shapes)["mesh"] > 0
