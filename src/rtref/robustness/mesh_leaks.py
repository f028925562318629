"""Rays aimed exactly at the edges and vertices of closed meshes: none may leak.

``python -m rtref.robustness.mesh_leaks [rays=10000000] [seed=0] [triangles=20000]``
(add ``RTREF_PRECISION=double`` for float64) traces, through the scene geometry the
integrators use (the BVH), rays at points on the edges and at the vertices of two closed
meshes: the displaced sphere of ``scenes/make_meshes.py`` and an octahedron subdivided
onto the unit sphere, whose edges in the coordinate planes give edge functions that are
exactly 0 for rays in those planes. Half the rays start at the mesh's centre (inside a
star-shaped closed mesh: every ray must hit), half outside, aimed at the point (they must
hit at or before it). A leak is a ray that hits nothing; prints the counts per mesh.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np

CHUNK = 1 << 20


def octasphere(levels: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and counter-clockwise faces of an octahedron subdivided ``levels`` times,
    the new vertices pushed onto the unit sphere."""
    v = [np.array(p, float) for p in
         [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]]
    f = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5),
         (0, 3, 5)]
    for _ in range(levels):
        mid: dict = {}

        def m(a, b, mid=mid):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                mid[key] = len(v) - 1
            return mid[key]

        f = [t for a, b, c in f for t in
             ((a, m(a, b), m(c, a)), (m(a, b), b, m(b, c)), (m(c, a), m(b, c), c),
              (m(a, b), m(b, c), m(c, a)))]
    return np.array(v), np.array(f)


def _displaced(triangles: int):
    root = Path(__file__).resolve().parents[3]
    spec = importlib.util.spec_from_file_location("make_meshes", root / "scenes/make_meshes.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    v, f, _ = mod.displaced_sphere(mod.sphere_n(triangles))
    return v, f


def targets(vertices: np.ndarray, faces: np.ndarray, n: int, rng) -> np.ndarray:
    """``n`` points: the vertices (in turn) and points on random edges, a third each in
    float32-exact positions on the edges' ends, midpoints and random fractions."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    pick = rng.integers(0, len(edges), n)
    s = rng.random(n)
    s[: n // 3] = 0.0  # vertices
    s[n // 3: 2 * n // 3] = 0.5  # midpoints
    a, b = vertices[edges[pick, 0]], vertices[edges[pick, 1]]
    return a + (b - a) * s[:, None]


def count_leaks(vertices: np.ndarray, faces: np.ndarray, rays: int, seed: int = 0) -> dict:
    """Trace ``rays`` rays at the edges and vertices of the closed mesh (vertices,
    faces), centred at the origin; ``{"rays", "leaks_inside", "leaks_outside"}``."""
    from rtref.core.backend import NUMPY_FLOAT, Array3f, Bool, Float, from_numpy
    from rtref.device.scene import build
    from rtref.geometry.ray import Ray
    from rtref.scene.description import Camera, Scene
    from rtref.scene.meshes import mesh_from_arrays

    scene = Scene(objects=[mesh_from_arrays(vertices, faces, smooth=False)], camera=Camera())
    geometry = build(scene, 1, 1).geometry
    rng = np.random.default_rng(seed)
    out = {"rays": 0, "leaks_inside": 0, "leaks_outside": 0}
    done = 0
    while done < rays:
        n = min(CHUNK, rays - done)
        p = targets(vertices, faces, n, rng)
        inside = np.arange(n) % 2 == 0
        o = np.where(inside[:, None], 0.0, p * 3.0 + rng.normal(0.0, 0.3, p.shape))
        d = p - o
        d /= np.linalg.norm(d, axis=1, keepdims=True)

        def arr(a):
            a = np.ascontiguousarray(a, NUMPY_FLOAT)
            return Array3f(*(from_numpy(Float, a[:, c]) for c in range(3)))

        hit = geometry.intersect(Ray(arr(o), arr(d), Float(np.inf)), Bool(True))
        valid = np.asarray(hit.valid)
        out["leaks_inside"] += int(np.count_nonzero(~valid & inside))
        out["leaks_outside"] += int(np.count_nonzero(~valid & ~inside))
        out["rays"] += n
        done += n
    return out


def main(argv: list[str]) -> int:
    args = dict(a.split("=", 1) for a in argv)
    rays, seed = int(args.get("rays", 10_000_000)), int(args.get("seed", 0))
    from rtref.core.backend import PRECISION

    meshes = {"octasphere (5 levels)": octasphere(5),
              "displaced sphere": _displaced(int(args.get("triangles", 20_000)))}
    leaks = 0
    for name, (v, f) in meshes.items():
        r = count_leaks(v, f, rays // len(meshes), seed)
        leaks += r["leaks_inside"] + r["leaks_outside"]
        print(f"{PRECISION}: {name}, {len(f)} triangles: {r['rays']} rays, "
              f"{r['leaks_inside']} leaks from inside, {r['leaks_outside']} from outside",
              flush=True)
    return 1 if leaks else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
