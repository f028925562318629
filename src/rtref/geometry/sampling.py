"""Sampling warps: local frames, directions on the sphere and hemisphere (uniform,
cosine-weighted, Phong lobes), points on the disk, and points by area on a shape group's
spheres and cylinders (for BSDFs, emitters, next-event estimation and photons)."""

from __future__ import annotations

import math

import numpy as np

from rtref.core.backend import Array2f, Array3f, Float, Matrix3f, UInt32, dr
from rtref.geometry.shapes import ShapeGroup, _gather


def uniform_sphere(u: Array2f) -> Array3f:
    """A unit vector uniformly distributed on the sphere (density 1 / (4 pi))."""
    z = dr.fma(-2.0, u.x, 1.0)
    r = dr.safe_sqrt(1.0 - z * z)
    s, c = dr.sincos(2.0 * dr.pi * u.y)
    return Array3f(r * c, r * s, z)


def uniform_disk(u: Array2f) -> Array2f:
    """A point uniformly distributed on the unit disk (density 1 / pi)."""
    r = dr.sqrt(u.x)
    s, c = dr.sincos(2.0 * dr.pi * u.y)
    return Array2f(r * c, r * s)


def coordinate_system(n: Array3f) -> tuple[Array3f, Array3f]:
    """Two unit vectors completing ``n`` to an orthonormal basis (Duff et al. 2017,
    "Building an orthonormal basis, revisited"): continuous, no square root."""
    sign = dr.copysign(1.0, n.z)
    a = -1.0 / (sign + n.z)
    b = n.x * n.y * a
    return (Array3f(dr.fma(n.x * n.x, sign * a, 1.0), sign * b, -sign * n.x),
            Array3f(b, dr.fma(n.y * n.y, a, sign), -n.y))


def from_frame(n: Array3f, v: Array3f) -> Array3f:
    """The vector with coordinates ``v`` in the frame whose z axis is ``n``."""
    s, t = coordinate_system(n)
    return dr.fma(s, v.x, dr.fma(t, v.y, n * v.z))


def square_to_cosine_hemisphere(u: Array2f) -> Array3f:
    """Cosine-weighted direction about +z (Malley: concentric disk, lifted)."""
    # Shirley-Chiu concentric mapping of [0,1)^2 to the unit disk.
    a, b = dr.fma(u.x, 2.0, -1.0), dr.fma(u.y, 2.0, -1.0)
    first = dr.abs(a) > dr.abs(b)
    r = dr.select(first, a, b)
    phi = dr.select(first, (dr.pi / 4) * b / a, dr.pi / 2 - (dr.pi / 4) * a / b)
    phi = dr.select((a == 0) & (b == 0), 0.0, phi)
    x, y = r * dr.cos(phi), r * dr.sin(phi)
    return Array3f(x, y, dr.safe_sqrt(1.0 - x * x - y * y))


def square_to_phong_lobe(u: Array2f, exponent: Float) -> Array3f:
    """Direction about +z with density ``(n+1)/(2 pi) cos^n``."""
    cos_a = dr.power(u.x, dr.rcp(exponent + 1.0))
    sin_a = dr.safe_sqrt(1.0 - cos_a * cos_a)
    s, c = dr.sincos(2.0 * dr.pi * u.y)
    return Array3f(sin_a * c, sin_a * s, cos_a)


def area(obj) -> float | None:
    """Surface area of a description primitive, or None where it cannot be sampled by
    area (a plane is infinite)."""
    kind = type(obj).__name__.lower()
    if kind == "sphere":
        return 4.0 * math.pi * obj.radius**2
    if kind == "cylinder":
        return 2.0 * math.pi * obj.radius * (obj.radius + obj.height)
    if kind == "mesh":  # the scale is uniform: areas grow by its square
        return obj.scale**2 * float(triangle_areas(obj.vertices, obj.faces).sum())
    return None


def triangle_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The area of every triangle ``faces`` (F, 3) of ``vertices`` (V, 3), float64."""
    v = np.asarray(vertices, np.float64)
    p0, p1, p2 = (v[faces[:, c]] for c in range(3))
    return 0.5 * np.linalg.norm(np.cross(p1 - p0, p2 - p0), axis=1)


def sample_area(g: ShapeGroup, i: int, u: Array2f) -> tuple[Array3f, Array3f]:
    """A point uniformly distributed by area on primitive ``i`` of ``g`` (unrolled
    index; in a triangle group, mesh ``i``), and its outward normal, both in world
    space."""
    if g.kind == "triangle":
        return _sample_mesh(g, i, u)
    R = _gather(Matrix3f, g.rotation, UInt32(i))
    pos = _gather(Array3f, g.position, UInt32(i))
    r = _gather(Float, g.radius, UInt32(i))
    if g.kind == "sphere":
        n = uniform_sphere(u)
        return dr.fma(n, r, pos), n
    # Cylinder: the side with probability of its share of the area, else a cap.
    h = _gather(Float, g.height, UInt32(i))
    side_share = h / (h + r)
    on_side = u.x < side_share
    us = Array2f(u.x / side_share, u.y)
    s, c = dr.sincos(2.0 * dr.pi * us.y)
    p_side, n_side = Array3f(r * c, r * s, (us.x - 0.5) * h), Array3f(c, s, 0.0)
    uc = (u.x - side_share) / (1.0 - side_share)
    top = uc < 0.5
    d = uniform_disk(Array2f(dr.select(top, 2 * uc, 2 * uc - 1), u.y)) * r
    z = dr.select(top, 0.5, -0.5) * h
    p_cap, n_cap = Array3f(d.x, d.y, z), Array3f(0, 0, dr.select(top, 1.0, -1.0))
    p = dr.select(on_side, p_side, p_cap)
    n = dr.select(on_side, n_side, n_cap)
    return R @ p + pos, R @ n


def _sample_mesh(g, i: int, u: Array2f) -> tuple[Array3f, Array3f]:
    """A point uniformly distributed by area on mesh ``i`` of triangle group ``g``: a
    triangle by its share of the area (the mesh's cumulative distribution ``g.area_cdf``
    over its faces ``g.mesh_faces[i]``, searched for ``u.x``, which is then reused inside
    the chosen interval), then a point uniform in it (``sqrt`` warp), with the triangle's
    geometric normal (its front: counter-clockwise)."""
    first, count = g.mesh_faces[i]
    # The search's bounds are the mesh's place in the group, fixed by the scene's
    # structure (a triangle count changes the number of halving steps).
    j = dr.binary_search(first, first + count - 1,
                         lambda j: dr.gather(Float, g.area_cdf, j) <= u.x)
    hi = dr.gather(Float, g.area_cdf, j)
    lo = dr.select(j > first, dr.gather(Float, g.area_cdf, j - 1, j > first), 0.0)
    ux = dr.clip((u.x - lo) / dr.maximum(hi - lo, 1e-30), 0.0, 1.0 - 2.0**-24)
    s = dr.sqrt(ux)
    b1, b2 = 1.0 - s, u.y * s
    p0, p1, p2 = (dr.gather(Array3f, q, j) for q in (g.p0, g.p1, g.p2))
    p = p0 * (1.0 - b1 - b2) + p1 * b1 + p2 * b2
    return p, dr.normalize(dr.cross(p1 - p0, p2 - p0))
