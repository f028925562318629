"""Write the mesh scenes and their mesh files, deterministically.

    python scenes/make_meshes.py                      # scenes/meshes/*.xml, *.ply, *.obj
    python scenes/make_meshes.py --sphere OUT.ply --triangles 1000000

* ``meshes/cornell-mesh.xml``: a Cornell box whose every part is a mesh: five walls and
  a ceiling as two-triangle PLY quads with UVs, facing into the room (counter-clockwise
  seen from inside); a tall box as an OBJ cube whose corners carry one ``vt`` per face
  (so the reader must split them) and flat normals, scaled and rotated by the scene; a
  smooth sphere mesh (``sphere-small.ply``, with vertex normals); an emitting quad under
  the ceiling whose front faces down.
* ``meshes/emitting-mesh.xml``: a closed emitting mesh (a displaced sphere) above a
  floor plane and a diffuse analytic sphere.
* ``--sphere``: a closed displaced sphere of about ``--triangles`` triangles (12 n^2 for
  the nearest n), binary PLY with vertex normals: the benchmarks' large mesh, written on
  demand and not kept in the repository (10^6 triangles are ~30 MB).

The sphere is a cube's six faces, each an n x n grid of cells split into two triangles,
pushed out to the unit sphere and displaced radially by ``r = 1 + a sin(k x) sin(k y)
sin(k z)``. Grid points on the cube's edges are the same integer lattice points for
every face that meets there, so merging them by their integer coordinates closes the
surface exactly: every edge belongs to exactly two triangles. Vertex normals are the
area-weighted sums of the adjacent faces' normals. Only numpy; the same bytes each run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "meshes"


# ---- Mesh files ---------------------------------------------------------------------


def write_ply(path: Path, vertices, faces, normals=None, uvs=None, binary: bool = True):
    """A PLY file: float32 ``x y z [nx ny nz] [u v]`` per vertex, ``uchar``/``int``
    triangle lists; little-endian binary or ASCII."""
    vertices = np.asarray(vertices, np.float32)
    cols, names = [vertices], ["x", "y", "z"]
    if normals is not None:
        cols, names = [*cols, np.asarray(normals, np.float32)], [*names, "nx", "ny", "nz"]
    if uvs is not None:
        cols, names = [*cols, np.asarray(uvs, np.float32)], [*names, "u", "v"]
    faces = np.asarray(faces, np.int64)
    header = "\n".join([
        "ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
        "comment written by rtref scenes/make_meshes.py",
        f"element vertex {len(vertices)}", *[f"property float {n}" for n in names],
        f"element face {len(faces)}", "property list uchar int vertex_indices",
        "end_header"]) + "\n"
    data = np.concatenate(cols, axis=1)
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        if binary:
            f.write(data.astype("<f4").tobytes())
            rows = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
            rows["n"], rows["i"] = 3, faces
            f.write(rows.tobytes())
        else:
            for row in data:
                f.write((" ".join(f"{x:.9g}" for x in row) + "\n").encode("ascii"))
            for tri in faces:
                f.write(f"3 {tri[0]} {tri[1]} {tri[2]}\n".encode("ascii"))


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted sums of the adjacent faces' normals, normalised."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    fn = np.cross(b - a, c - a)  # length = twice the area
    n = np.stack([np.bincount(faces.ravel(), np.repeat(fn[:, k], 3), len(vertices))
                  for k in range(3)], axis=1)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def displaced_sphere(n: int, amplitude: float = 0.05, frequency: float = 9.0):
    """(vertices, faces, normals) of the closed displaced sphere with ``12 n^2``
    triangles, counter-clockwise seen from outside (module docstring)."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    points, quads, base = [], [], 0
    cell = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    for axis in range(3):
        for side in (0, n):
            p = np.zeros((len(i), 3), np.int64)
            p[:, axis], p[:, (axis + 1) % 3], p[:, (axis + 2) % 3] = side, i, j
            points.append(p)
            q = np.stack([cell, cell + n + 1, cell + n + 2, cell + 1], axis=1) + base
            # (axis+1, axis+2) is a right-handed pair with +axis: counter-clockwise from
            # outside on the + side, clockwise on the - side.
            quads.append(q if side == n else q[:, ::-1])
            base += len(p)
    lattice = np.concatenate(points)
    unique, inverse = np.unique(lattice, axis=0, return_inverse=True)
    quads = inverse.ravel()[np.concatenate(quads)]
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    c = 2.0 * unique / n - 1.0
    d = c / np.linalg.norm(c, axis=1, keepdims=True)
    r = 1.0 + amplitude * np.prod(np.sin(frequency * d), axis=1)
    vertices = d * r[:, None]
    return vertices, faces, vertex_normals(vertices, faces)


def sphere_n(triangles: int) -> int:
    """The n whose ``12 n^2`` is nearest ``triangles``."""
    return max(1, round((triangles / 12) ** 0.5))


# ---- The Cornell box of meshes --------------------------------------------------------

# The room: x in [X0, X1] (camera at x = -0.4 looking +x), y and z in [-H, H].
X0, X1, H = -0.5, 4.0, 1.5


def _quad(corners) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two triangles (0, 1, 2), (0, 2, 3) over four corners given counter-clockwise from
    the front, with UVs (0, 0), (1, 0), (1, 1), (0, 1)."""
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    return np.asarray(corners, float), np.array([[0, 1, 2], [0, 2, 3]]), uv


def _walls() -> dict[str, tuple]:
    """The room's quads, each counter-clockwise seen from inside the room."""
    lo, hi = (X0, -H, -H), (X1, H, H)
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    return {
        "floor": _quad([(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)]),
        "ceiling": _quad([(x0, y0, z1), (x0, y1, z1), (x1, y1, z1), (x1, y0, z1)]),
        "left": _quad([(x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)]),
        "right": _quad([(x0, y0, z0), (x0, y0, z1), (x1, y0, z1), (x1, y0, z0)]),
        "back": _quad([(x1, y0, z0), (x1, y0, z1), (x1, y1, z1), (x1, y1, z0)]),
        "front": _quad([(x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1)]),
    }


CUBE_OBJ = """\
# A unit cube centred at the origin: 8 positions, one vt per face corner (24 uses), one
# vn per face, quads counter-clockwise seen from outside.
v -0.5 -0.5 -0.5
v 0.5 -0.5 -0.5
v 0.5 0.5 -0.5
v -0.5 0.5 -0.5
v -0.5 -0.5 0.5
v 0.5 -0.5 0.5
v 0.5 0.5 0.5
v -0.5 0.5 0.5
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 -1
vn 0 0 1
vn 0 -1 0
vn 1 0 0
vn 0 1 0
vn -1 0 0
f 1/1/1 4/2/1 3/3/1 2/4/1
f 5/1/2 6/2/2 7/3/2 8/4/2
f 1/1/3 2/2/3 6/3/3 5/4/3
f 2/1/4 3/2/4 7/3/4 6/4/4
f 3/1/5 4/2/5 8/3/5 7/4/5
f 4/1/6 1/2/6 5/3/6 8/4/6
"""

WALL_COLORS = {"floor": (0.75, 0.75, 0.75), "ceiling": (0.75, 0.75, 0.75),
               "left": (0.75, 0.15, 0.12), "right": (0.15, 0.6, 0.15),
               "back": (0.2, 0.3, 0.7), "front": (0.7, 0.6, 0.2)}

CORNELL_XML = """<?xml version="1.0"?>
<!-- A Cornell box made of meshes (written by scenes/make_meshes.py): PLY quads for the
     walls, an OBJ box with split UVs, a smooth sphere mesh, an emitting quad. -->
<scene>
  <camera fov="60">
    <position x="-0.4" y="0" z="0"/>
  </camera>
  <render width="256" height="192" spp="256" max_depth="8" integrator="path"/>
{walls}
  <mesh file="box.obj" scale="0.8" smooth="false" name="box">
    <surface><color r="0.75" g="0.75" b="0.75"/></surface>
    <position x="2.9" y="0.6" z="-1.1"/>
    <rotate x="0" y="0" z="0.06"/>
  </mesh>
  <mesh file="sphere-small.ply" scale="0.5" name="ball">
    <surface><color r="0.6" g="0.55" b="0.3"/></surface>
    <position x="2.0" y="-0.7" z="-1.0"/>
  </mesh>
  <mesh file="light.ply" name="lamp">
    <surface><color r="0" g="0" b="0"/><emission r="12" g="11" b="9"/></surface>
  </mesh>
</scene>
"""

WALL_XML = """  <mesh file="{name}.ply" name="{name}">
    <surface><color r="{c[0]}" g="{c[1]}" b="{c[2]}"/></surface>
  </mesh>"""

EMITTING_XML = """<?xml version="1.0"?>
<!-- An emitting closed mesh (written by scenes/make_meshes.py) above a floor, beside a
     diffuse sphere: an area light whose shape is a triangle mesh. -->
<scene>
  <camera fov="45">
    <position x="-1" y="0" z="0.6"/>
    <rotate x="0" y="0.03" z="0"/>
  </camera>
  <render width="160" height="120" spp="256" max_depth="6" integrator="path"/>
  <plane name="floor">
    <surface><color r="0.7" g="0.7" b="0.7"/></surface>
  </plane>
  <sphere radius="0.5" name="ball">
    <surface><color r="0.6" g="0.3" b="0.2"/></surface>
    <position x="3" y="0.6" z="0.5"/>
  </sphere>
  <mesh file="glow.ply" scale="0.35" name="glow">
    <surface><color r="0" g="0" b="0"/><emission r="6" g="6" b="5"/></surface>
    <position x="3" y="-0.6" z="0.9"/>
  </mesh>
</scene>
"""


def write_scenes(out: Path = OUT) -> list[Path]:
    """Write the mesh scenes and their mesh files into ``out``; returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (v, f, uv) in _walls().items():
        written.append(out / f"{name}.ply")
        write_ply(written[-1], v, f, uvs=uv, binary=False)
    # The lamp: a square under the ceiling, front (counter-clockwise) facing down.
    y, z = 0.45, H - 1e-3
    v, f, uv = _quad([(1.6, -y, z), (1.6, y, z), (2.4, y, z), (2.4, -y, z)])
    written.append(out / "light.ply")
    write_ply(written[-1], v, f, uvs=uv, binary=False)
    written.append(out / "box.obj")
    written[-1].write_text(CUBE_OBJ)
    v, f, n = displaced_sphere(12, amplitude=0.0)
    written.append(out / "sphere-small.ply")
    write_ply(written[-1], v, f, normals=n)
    v, f, n = displaced_sphere(8, amplitude=0.08, frequency=5.0)
    written.append(out / "glow.ply")
    write_ply(written[-1], v, f, normals=n)
    walls = "\n".join(WALL_XML.format(name=k, c=c) for k, c in WALL_COLORS.items())
    written.append(out / "cornell-mesh.xml")
    written[-1].write_text(CORNELL_XML.format(walls=walls))
    written.append(out / "emitting-mesh.xml")
    written[-1].write_text(EMITTING_XML)
    return written


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sphere", type=Path, help="write the large displaced sphere here")
    parser.add_argument("--triangles", type=int, default=1_000_000)
    args = parser.parse_args(argv)
    if args.sphere is not None:
        v, f, n = displaced_sphere(sphere_n(args.triangles))
        write_ply(args.sphere, v, f, normals=n)
        print(f"wrote {args.sphere} ({len(f)} triangles, {len(v)} vertices)")
        return
    for path in write_scenes():
        print(f"wrote {path.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
