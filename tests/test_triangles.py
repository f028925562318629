"""The watertight ray-triangle test and the triangle surface.

Watertightness: rays aimed exactly at the vertices and edges of a closed convex mesh (a
subdivided octahedron on the unit sphere, whose edges in the coordinate planes give
edge functions that are exactly 0 for rays in those planes) cross it exactly once from
the centre and exactly twice from outside, counted over every triangle (brute force),
in float32 and in float64 (a child process). Fails if a ray leaks between triangles (0
or 1 crossing) or is counted by two (the tie-break), e.g. with the exact-sign fallback
or the edge rule removed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from rtref.core.backend import Array3f, Float, UInt32, dr, from_numpy
from rtref.geometry.ray import Ray
from rtref.geometry.triangles import TriangleGroup, ray_frame, watertight
from rtref.robustness.mesh_leaks import octasphere


def _crossings(levels: int = 2, seed: int = 3) -> dict[str, np.ndarray]:
    """Per set of rays, the number of triangles each ray hits (t > 0)."""
    v, f = octasphere(levels)
    g = TriangleGroup.from_numpy(v, f, 0)
    vf = np.asarray([np.asarray(g.vertices[c]) for c in range(3)], np.float64).T
    rng = np.random.default_rng(seed)
    edges = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]),
                              axis=1), axis=0)
    s = rng.random((len(edges), 8))
    on_edges = (vf[edges[:, 0], None] * (1 - s[..., None])
                + vf[edges[:, 1], None] * s[..., None]).reshape(-1, 3)
    targets = np.concatenate([vf, on_edges])
    # Rays in the coordinate planes, parallel to an axis, through vertices and points of
    # those planes on the mesh: edge functions exactly 0.
    axis_o, axis_d = [], []
    for k in range(3):
        on_plane = targets[np.abs(targets[:, k]) < 1e-12]
        for j in range(3):
            if j == k:
                continue
            d = np.zeros(3)
            d[j] = -1.0
            # Not where the ray would graze the sphere (the target's j-th coordinate 0).
            o = on_plane[np.abs(on_plane[:, j]) > 1e-3].copy()
            o[:, j] = 3.0
            axis_o.append(o)
            axis_d.append(np.broadcast_to(d, o.shape))
    sets = {
        "from centre": (np.zeros_like(targets), targets),
        "from outside": (targets * 3 + rng.normal(0, 0.3, targets.shape), None),
        "axis parallel": (np.concatenate(axis_o), np.concatenate(axis_d)),
    }
    out = {}
    for name, (o, d) in sets.items():
        if d is None:
            d = targets - o
        elif name == "from centre":
            d = d - o
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        ray = Ray(Array3f(*(from_numpy(Float, o[:, c]) for c in range(3))),
                  Array3f(*(from_numpy(Float, d[:, c]) for c in range(3))), Float(np.inf))
        frame = ray_frame(ray)

        def body(i, n, frame=frame):
            t, hit = watertight(g.value("p0", i), g.value("p1", i), g.value("p2", i), frame)
            return i + 1, n + dr.select(hit & (t > 0), UInt32(1), UInt32(0))

        _, n = dr.while_loop((UInt32(0), UInt32(0)), lambda i, n: i < g.count, body)
        out[name] = np.asarray(n)
    return out


EXPECTED = {"from centre": 1, "from outside": 2, "axis parallel": 2}


def _check(counts):
    for name, n in counts.items():
        bad = np.count_nonzero(n != EXPECTED[name])
        assert bad == 0, f"{name}: {bad} of {len(n)} rays cross {np.unique(n)} times"


def test_watertight_single():
    _check(_crossings())


def test_watertight_double():
    src = Path(__file__).resolve().parents[1] / "src"
    env = dict(os.environ, RTREF_PRECISION="double",
               PYTHONPATH=os.pathsep.join([str(src), str(Path(__file__).parent)]))
    code = ("import test_triangles as t, rtref.core.backend as b; "
            "assert b.PRECISION == 'double'; t._check(t._crossings()); print('ok')")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True)
    assert proc.returncode == 0 and "ok" in proc.stdout, proc.stderr[-3000:]


def test_surface_normals_uv_derivatives():
    """One triangle with known normal, UVs and dp/du, dp/dv (solved by hand): p0 = 0,
    p1 = (2, 0, 0), p2 = (0, 3, 0), uv (0,0), (1,0), (0,1): dp/du = (2,0,0),
    dp/dv = (0,3,0); geometric normal +z (counter-clockwise); shading normal from the
    vertex normals at the barycentric point."""
    v = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0]], float)
    ns = np.array([[0, 0, 1], [1, 0, 1], [0, 0, 1]], float)
    ns /= np.linalg.norm(ns, axis=1, keepdims=True)
    g = TriangleGroup.from_numpy(v, [[0, 1, 2]], 0, normals=ns,
                                 uvs=[[0, 0], [1, 0], [0, 1]])
    ray = Ray(Array3f(0.5, 0.6, 2.0), Array3f(0, 0, -1.0), Float(2.0))
    sg = g.surface(UInt32(0), ray(Float(2.0)), UInt32(0), True, True, True, ray)
    assert np.allclose(np.asarray(sg.n).ravel(), [0, 0, 1])
    assert np.allclose(np.asarray(sg.p).ravel(), [0.5, 0.6, 0])
    assert np.allclose(np.asarray(sg.uv).ravel(), [0.25, 0.2], atol=1e-6)
    assert np.allclose(np.asarray(sg.dp_du).ravel(), [2, 0, 0], atol=1e-6)
    assert np.allclose(np.asarray(sg.dp_dv).ravel(), [0, 3, 0], atol=1e-6)
    b = np.array([1 - 0.25 - 0.2, 0.25, 0.2])
    want = b @ ns
    assert np.allclose(np.asarray(sg.ns).ravel(), want / np.linalg.norm(want), atol=1e-6)


def _exact_inside(a, b, c) -> bool:
    """Whether the origin lies strictly inside the 2D triangle ``a b c`` (rationals)."""
    from fractions import Fraction as Q

    def edge(p, q):  # twice the signed area of (origin, p, q)
        return Q(p[0]) * Q(q[1]) - Q(p[1]) * Q(q[0])

    s = [edge(b, c), edge(c, a), edge(a, b)]
    return all(x > 0 for x in s) or all(x < 0 for x in s)


def _rounds_to_zero(rng) -> tuple[tuple, tuple]:
    """Float32 points ``B``, ``C`` about (1, 0) and (-1, 0) whose line passes beside the
    origin so closely that ``Cx By - Cy Bx`` rounds to 0 in float32 but is not 0."""
    f32 = np.float32
    while True:
        bx, cx = f32(1 + rng.uniform(0, 0.5)), f32(-1 - rng.uniform(0, 0.5))
        by = f32(rng.uniform(1e-3, 1e-2))
        target = float(cx) * float(by) / float(bx)
        for cy in (f32(target), np.nextafter(f32(target), f32(0)),
                   np.nextafter(f32(target), f32(-1))):
            exact = float(cx) * float(by) - float(cy) * float(bx)  # exact: 48-bit products
            if f32(float(cx) * float(by)) == f32(float(cy) * float(bx)) and exact != 0:
                return (float(bx), float(by)), (float(cx), float(cy))


def test_edge_function_rounding_to_zero_takes_the_exact_side():
    """A ray beside the shared edge ``B C`` of two triangles, so close that the edge
    function rounds to exactly 0 in float32 although it is not 0: the triangle that
    exactly contains the ray is hit, the other one not (rational arithmetic decides; 20
    edges, each in both orientations, by a half turn about the ray, so that the edge's
    direction points both ways). Fails if the exact sign is skipped where it is needed
    (the tie-break rule would then pick a side by the edge's direction alone, wrong for
    one of the two orientations)."""
    rng = np.random.default_rng(5)
    ray = Ray(Array3f(0.0, 0.0, -1.0), Array3f(0.0, 0.0, 1.0), Float(np.inf))
    for _ in range(20):
        B, C = _rounds_to_zero(rng)
        for sign in (1.0, -1.0):
            b, c = (sign * B[0], sign * B[1]), (sign * C[0], sign * C[1])
            tris = [((0.0, sign * 10.0), b, c), ((0.0, sign * -10.0), c, b)]
            want = [_exact_inside(*t) for t in tris]
            assert sum(want) == 1
            for tri, w in zip(tris, want, strict=True):
                t, hit = watertight(*(Array3f(x, y, 0.0) for x, y in tri), ray_frame(ray))
                assert bool(hit[0]) == w, (tri, w)
                if w:
                    assert float(t[0]) == 1.0
