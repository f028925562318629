"""Triangles in world space, and the watertight ray-triangle test.

A :class:`TriangleGroup` is a mesh's triangles (or several meshes'): per-vertex
positions, optional shading normals and UVs, three vertex indices and a material per
face. The intersection is that of Woop, Benthin and Wald, "Watertight Ray/Triangle
Intersection" (JCGT 2(1), 2013): the vertices are moved into a frame where the ray is
the +z axis through the origin (a permutation that makes the ray's dominant axis z, then
a shear), and the triangle contains the ray iff the three 2D edge functions

    U = Cx By - Cy Bx,   V = Ax Cy - Ay Cx,   W = Bx Ay - By Ax

have one sign. Each sheared vertex is computed from that vertex and the ray alone, so
two triangles sharing an edge evaluate that edge's function on bit-identical inputs, with
opposite signs: no ray passes between them. Where an edge function rounds to 0 its sign
is recomputed exactly (float32: in float64, where the products of two float32 values are
exact; float64: Kahan's fma difference of products, whose relative error is under 2 ulp,
so its sign and its zero are exact).

A ray that passes exactly through an edge or a vertex (an exact 0) would then hit every
triangle around it. Ties are broken by simulation of simplicity: the ray is moved by an
infinitesimal ``delta = (-eps, eps^2)`` in the sheared plane, which decides an edge
function of exactly 0 by the direction of its edge (``e_y > 0``, or ``e_y = 0`` and
``e_x > 0``, after orienting the triangle counter-clockwise). The same ``delta`` for every
triangle means that a ray through a shared edge or vertex of a closed mesh is inside
exactly one of the triangles around it (the rasteriser's top-left rule, for the same
reason).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtref.core.backend import (
    NUMPY_FLOAT,
    PRECISION,
    Array2f,
    Array3f,
    Array4f,
    Bool,
    Float,
    Float64,
    UInt32,
    dr,
    from_numpy,
)
from rtref.geometry.ray import INF, Interval, Ray
from rtref.geometry.shapes import BOUNDS_PAD, ShapeGroup, SurfaceGeometry, _gather


@dataclass
class RayFrame:
    """The per-ray part of the watertight test, computed once per ray: the permutation
    that makes ``|d_kz|`` largest (``kx``, ``ky`` swapped where ``d_kz < 0``, which keeps
    the winding), and the shear ``S = (d_kx / d_kz, d_ky / d_kz, 1 / d_kz)``."""

    o: Array3f
    x_is: tuple[Bool, Bool]  # kx == 0, kx == 1
    y_is: tuple[Bool, Bool]
    z_is: tuple[Bool, Bool]
    S: Array3f


def _pick(v: Array3f, is_: tuple[Bool, Bool]) -> Float:
    return dr.select(is_[0], v.x, dr.select(is_[1], v.y, v.z))


def ray_frame(ray: Ray) -> RayFrame:
    a = dr.abs(ray.d)
    kz = dr.select((a.x >= a.y) & (a.x >= a.z), UInt32(0),
                   dr.select(a.y >= a.z, UInt32(1), UInt32(2)))
    kx = dr.select(kz == 2, UInt32(0), kz + 1)
    ky = dr.select(kx == 2, UInt32(0), kx + 1)
    z_is = (kz == 0, kz == 1)
    dz = _pick(ray.d, z_is)
    swap = dz < 0
    kx, ky = dr.select(swap, ky, kx), dr.select(swap, kx, ky)
    x_is, y_is = (kx == 0, kx == 1), (ky == 0, ky == 1)
    S = Array3f(_pick(ray.d, x_is) / dz, _pick(ray.d, y_is) / dz, 1.0 / dz)
    return RayFrame(ray.o, x_is, y_is, z_is, S)


def _sheared(v: Array3f, f: RayFrame) -> tuple[Float, Float, Float]:
    """Vertex ``v`` in the ray's frame: ``(x, y)`` sheared and the unscaled ``z``.
    Explicit fmas: every triangle must compute a shared vertex bit for bit alike."""
    a = v - f.o
    az = _pick(a, f.z_is)
    return dr.fma(-f.S.x, az, _pick(a, f.x_is)), dr.fma(-f.S.y, az, _pick(a, f.y_is)), az


def _exact_sign(p: Float, q: Float, r: Float, s: Float, rounded: Float) -> Float:
    """The sign (-1, 0, 1) of ``p q - r s``, exact; ``rounded`` is its float value."""
    if PRECISION == "double":
        w = r * s
        exact = dr.fma(p, q, -w) + dr.fma(-r, s, w)
    else:
        exact = Float64(p) * Float64(q) - Float64(r) * Float64(s)
    exact_sign = dr.select(exact > 0, 1.0, dr.select(exact < 0, -1.0, 0.0))
    return dr.select(rounded == 0, Float(exact_sign), _sign(rounded))


def _sign(x: Float) -> Float:
    return Float(dr.select(x > 0, 1.0, dr.select(x < 0, -1.0, 0.0)))


def _owns(ex: Float, ey: Float) -> Bool:
    """Whether the infinitesimally moved ray lies left of an edge of direction ``e``
    through it (see the module docstring)."""
    return (ey > 0) | ((ey == 0) & (ex > 0))


def watertight(p0: Array3f, p1: Array3f, p2: Array3f, f: RayFrame) -> tuple[Float, Bool]:
    """Distance along the ray's line to triangle ``p0 p1 p2`` (any sign) and whether
    the line meets it (Woop, Benthin and Wald 2013, with exact signs and tie-breaks)."""
    Ax, Ay, Az = _sheared(p0, f)
    Bx, By, Bz = _sheared(p1, f)
    Cx, Cy, Cz = _sheared(p2, f)
    # ---- Edge functions and their exact signs ----
    U = Cx * By - Cy * Bx
    V = Ax * Cy - Ay * Cx
    W = Bx * Ay - By * Ax
    # Where no edge function rounds to 0, the rounded signs are exact and none is 0: the
    # line meets the triangle iff they agree. Exact signs cost more than the rest of the
    # test (float64 products in float32) and, with the tie-break for an exact 0, matter
    # only where one rounds to 0 (an exact 0 rounds to 0): a branch that the lanes of a
    # SIMD packet skip together when none has a 0.
    def exact(Ax, Ay, Bx, By, Cx, Cy, U, V, W):
        signs = (_exact_sign(Cx, By, Cy, Bx, U), _exact_sign(Ax, Cy, Ay, Cx, V),
                 _exact_sign(Bx, Ay, By, Ax, W))
        pos = (signs[0] > 0) | (signs[1] > 0) | (signs[2] > 0)
        neg = (signs[0] < 0) | (signs[1] < 0) | (signs[2] < 0)
        # ---- Inside: one sign, zeros decided by their edge (U: C->B, V: A->C, W: B->A) ----
        sigma = dr.select(pos, 1.0, -1.0)
        inside = pos ^ neg
        edges = ((Bx - Cx, By - Cy), (Cx - Ax, Cy - Ay), (Ax - Bx, Ay - By))
        for s, (ex, ey) in zip(signs, edges, strict=True):
            inside &= (s != 0) | _owns(sigma * ex, sigma * ey)
        return inside

    def rounded(Ax, Ay, Bx, By, Cx, Cy, U, V, W):
        return ((U > 0) & (V > 0) & (W > 0)) | ((U < 0) & (V < 0) & (W < 0))

    inside = dr.if_stmt((Ax, Ay, Bx, By, Cx, Cy, U, V, W), (U == 0) | (V == 0) | (W == 0),
                        exact, rounded, label="rtref.exact_sign")
    # ---- Distance: the scaled z of the barycentric combination ----
    det = U + V + W
    T = f.S.z * (U * Az + V * Bz + W * Cz)
    t = T / det
    return t, inside & (det != 0) & dr.isfinite(t)


LEAF_STRIDE = 12  # values a triangle in leaf order: three 4-wide packets


class TriangleGroup(ShapeGroup):
    """Triangles, counter-clockwise seen from their front (out of a closed mesh).

    ``vertices`` (V) world positions; ``i0``, ``i1``, ``i2`` (F) vertex indices;
    ``normals`` (V, optional) shading normals; ``uvs`` (V, optional); ``material`` (F).
    The intersection reads per-face copies of the three vertices (one gather level
    fewer than through the indices, 36 bytes a face in float32).
    """

    kind = "triangle"
    interval_fields = ("p0", "p1", "p2")

    def __init__(self, vertices: Array3f, i0: UInt32, i1: UInt32, i2: UInt32,
                 material: UInt32, normals: Array3f | None = None,
                 uvs: Array2f | None = None):
        self.vertices, self.i0, self.i1, self.i2 = vertices, i0, i1, i2
        self.normals, self.uvs, self.material = normals, uvs, material
        self.count = dr.width(i0)
        self.p0 = dr.gather(Array3f, vertices, i0)
        self.p1 = dr.gather(Array3f, vertices, i1)
        self.p2 = dr.gather(Array3f, vertices, i2)
        dr.eval(self.p0, self.p1, self.p2)
        self.__post_init__()

    @classmethod
    def from_numpy(cls, vertices, faces, material, normals=None, uvs=None) -> TriangleGroup:
        """From host arrays: ``vertices`` (V, 3), ``faces`` (F, 3) indices, ``material``
        (F,) or one index for all, ``normals`` (V, 3), ``uvs`` (V, 2)."""
        v = np.asarray(vertices, dtype=NUMPY_FLOAT).reshape(-1, 3)
        fc = np.asarray(faces, dtype=np.uint32).reshape(-1, 3)
        mat = np.broadcast_to(np.asarray(material, dtype=np.uint32), (len(fc),))

        def vec(tp, a, n):
            return tp(*(from_numpy(Float, a[:, c]) for c in range(n)))

        return cls(vec(Array3f, v, 3), *(from_numpy(UInt32, fc[:, c]) for c in range(3)),
                   from_numpy(UInt32, mat),
                   None if normals is None else vec(Array3f, np.asarray(
                       normals, dtype=NUMPY_FLOAT).reshape(-1, 3), 3),
                   None if uvs is None else vec(Array2f, np.asarray(
                       uvs, dtype=NUMPY_FLOAT).reshape(-1, 2), 2))

    # ---- Bounds (for the BVH) ----
    def bounds(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Host ``(lo, hi)``, (n, 3) float64, of the first ``n`` triangles."""
        p = [np.stack([np.asarray(q[c], dtype=np.float64)[:n] for c in range(3)], axis=1)
             for q in (self.p0, self.p1, self.p2)]
        lo = np.minimum(np.minimum(p[0], p[1]), p[2])
        hi = np.maximum(np.maximum(p[0], p[1]), p[2])
        # Padded in every axis by a share of the box's size and distance from the origin,
        # also where the triangle is flat in that axis: a ray lying in a tight box's face
        # (a direction component of 0, the origin in the face's plane) is outside the
        # slab or not by the sign of that 0, while the triangle test's tie-break may take
        # the triangle (rays from a closed mesh's centre leaked through 5 % of such boxes).
        pad = BOUNDS_PAD * (0.5 * (hi - lo).max(axis=1, keepdims=True)
                            + np.abs(0.5 * (lo + hi)).max(axis=1, keepdims=True))
        return lo - pad, hi + pad

    def device_bytes(self) -> int:
        """Device memory this group holds [bytes]."""
        arrays = [self.vertices, self.i0, self.i1, self.i2, self.material, self.p0,
                  self.p1, self.p2, self.normals, self.uvs]
        return sum(_nbytes(a) for a in arrays if a is not None)

    # ---- Intersection ----
    def ray_data(self, ray: Ray) -> RayFrame:
        return ray_frame(ray)

    def interval(self, i, ray: Ray, frame: RayFrame | None = None) -> Interval:
        """A triangle is not a solid: the degenerate interval ``[t, t]`` at its hit."""
        f = frame if frame is not None else ray_frame(ray)
        t, found = watertight(self.value("p0", i), self.value("p1", i), self.value("p2", i), f)
        return Interval(dr.select(found, t, INF), dr.select(found, t, -INF),
                        UInt32(0), UInt32(0))

    # ---- Leaf-ordered vertices (for the BVH) ----
    def leaf_data(self, order: np.ndarray) -> Float:
        """The vertices of triangles ``order`` (a BVH's leaf slots), 12 values a slot:
        ``p0``, ``p1``, ``p2`` and 3 unused, so that a slot's triangle is three 4-wide
        packet gathers from one address instead of a gather of its index and nine
        scalar gathers. Copied on the device (gradients reach ``p0``, ``p1``, ``p2``)."""
        n = len(order)
        idx = from_numpy(UInt32, np.asarray(order, np.uint32))
        base = dr.arange(UInt32, n) * LEAF_STRIDE
        out = dr.zeros(Float, LEAF_STRIDE * n)
        for k, q in enumerate((self.p0, self.p1, self.p2)):
            v = dr.gather(Array3f, q, idx)
            for c in range(3):
                dr.scatter(out, v[c], base + (3 * k + c))
        dr.eval(out)
        return out

    def leaf_hit(self, leaves: Float, slot: UInt32, frame: RayFrame, tmax: Float,
                 active: Bool) -> tuple[Float, UInt32, Bool]:
        """:meth:`interval`'s first hit in ``(0, tmax)`` for the triangle in leaf slot
        ``slot`` of ``leaves`` (:meth:`leaf_data`): the same vertices, so bit for bit the
        same result. ``(t, face, found)`` as :meth:`Interval.first_hit` gives them."""
        a = dr.gather(Array4f, leaves, 3 * slot, active)
        b = dr.gather(Array4f, leaves, 3 * slot + 1, active)
        c = dr.gather(Array4f, leaves, 3 * slot + 2, active)
        t, found = watertight(Array3f(a.x, a.y, a.z), Array3f(a.w, b.x, b.y),
                              Array3f(b.z, b.w, c.x), frame)
        return t, UInt32(0), found & (t > 0) & (t < tmax)

    # ---- Surface ----
    def surface(self, i, p, face, active, need_uv, need_dp=False, ray=None):
        p0 = _gather(Array3f, self.p0, i, active)
        p1 = _gather(Array3f, self.p1, i, active)
        p2 = _gather(Array3f, self.p2, i, active)
        e1, e2 = p1 - p0, p2 - p0
        ng = dr.cross(e1, e2)
        # ---- Barycentrics of the hit: of the ray's line (Moller-Trumbore), else of p ----
        if ray is not None:
            q = dr.cross(ray.d, e2)
            inv = 1.0 / dr.dot(e1, q)
            s = ray.o - p0
            b1 = dr.dot(s, q) * inv
            b2 = dr.dot(ray.d, dr.cross(s, e1)) * inv
        else:
            inv = 1.0 / dr.squared_norm(ng)
            s = p - p0
            b1 = dr.dot(dr.cross(s, e2), ng) * -inv
            b2 = dr.dot(dr.cross(e1, s), ng) * inv
        b1, b2 = dr.clip(b1, 0.0, 1.0), dr.clip(b2, 0.0, 1.0)
        b0 = dr.maximum(1.0 - b1 - b2, 0.0)
        # A point on the triangle's plane, not ray(t) (off it by t's rounding).
        p = b0 * p0 + b1 * p1 + b2 * p2
        n = dr.normalize(ng)
        ns = n
        if self.normals is not None or self.uvs is not None:
            i0 = _gather(UInt32, self.i0, i, active)
            i1 = _gather(UInt32, self.i1, i, active)
            i2 = _gather(UInt32, self.i2, i, active)
        if self.normals is not None:
            nv = [dr.gather(Array3f, self.normals, j, active) for j in (i0, i1, i2)]
            ns = dr.normalize(b0 * nv[0] + b1 * nv[1] + b2 * nv[2])
            ns = dr.select(dr.all(dr.isfinite(ns)), ns, n)
        sg = SurfaceGeometry(n, p=p, ns=ns)
        if not (need_uv or need_dp):
            return sg
        # ---- UVs from the file, else (0,0), (1,0), (1,1) (pbrt's and Mitsuba's) ----
        if self.uvs is not None:
            t0, t1, t2 = (dr.gather(Array2f, self.uvs, j, active) for j in (i0, i1, i2))
        else:
            t0, t1, t2 = Array2f(0, 0), Array2f(1, 0), Array2f(1, 1)
        if need_uv:
            sg.uv = b0 * t0 + b1 * t1 + b2 * t2
        if need_dp:
            sg.dp_du, sg.dp_dv = uv_derivatives(e1, e2, t1 - t0, t2 - t0, n)
        return sg


def uv_derivatives(e1: Array3f, e2: Array3f, d1: Array2f, d2: Array2f,
                   n: Array3f) -> tuple[Array3f, Array3f]:
    """``dp/du``, ``dp/dv`` of a triangle with edges ``e1 = p1 - p0``, ``e2 = p2 - p0``
    and UV differences ``d1``, ``d2``: the solution of ``e1 = d1.u dp/du + d1.v dp/dv``,
    ``e2 = d2.u dp/du + d2.v dp/dv`` (pbrt-v4, ``Triangle::InteractionFromIntersection``).
    Degenerate UVs: any frame of the tangent plane."""
    det = d1.x * d2.y - d1.y * d2.x
    inv = 1.0 / det
    du = (d2.y * e1 - d1.y * e2) * inv
    dv = (d1.x * e2 - d2.x * e1) * inv
    ok = (det != 0) & dr.all(dr.isfinite(du)) & dr.all(dr.isfinite(dv)) & \
        (dr.squared_norm(dr.cross(du, dv)) > 0)
    # Frisvad / Duff et al. orthonormal basis of n.
    sgn = dr.copysign(1.0, n.z)
    a = -1.0 / (sgn + n.z)
    b = n.x * n.y * a
    s = Array3f(1.0 + sgn * n.x * n.x * a, sgn * b, -sgn * n.x)
    t = Array3f(b, sgn + n.y * n.y * a, -n.y)
    return dr.select(ok, du, s), dr.select(ok, dv, t)


def _nbytes(a) -> int:
    if dr.is_array_v(a) and dr.depth_v(a) > 1:
        return sum(_nbytes(a[c]) for c in range(len(a)))
    return dr.width(a) * dr.itemsize_v(a)


__all__ = ["RayFrame", "TriangleGroup", "ray_frame", "uv_derivatives",
           "watertight"]
