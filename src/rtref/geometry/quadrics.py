"""Spheres, planes and cylinders: the quadric kinds of :mod:`rtref.geometry.shapes`, each
a structure-of-arrays group answering ``interval`` and ``surface`` in its primitive's
frame (an axis-aligned solid at the origin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtref.core.backend import Array2f, Array3f, Bool, Float, Matrix3f, UInt32, dr
from rtref.geometry.derivatives import (
    BOTTOM,
    SIDE,
    TOP,
    cylinder_dpdu_dpdv,
    plane_dpdu_dpdv,
    sphere_dpdu_dpdv,
)
from rtref.geometry.ray import INF, Interval, Ray
from rtref.geometry.shapes import (
    ShapeGroup,
    SurfaceGeometry,
    _gather,
    _host_column,
    _padded,
    transpose,
)

INV_TWO_PI = 0.5 / dr.pi


def solve_quadratic(a: Float, b_half: Float, c: Float, disc: Float) -> tuple[Float, Float, Bool]:
    """Roots of ``a t^2 + 2 b_half t + c = 0`` given the quarter discriminant ``disc``.

    Uses ``q = -(b + sign(b) sqrt(disc))``, ``t0 = q / a``, ``t1 = c / q`` (Numerical
    Recipes 5.6; Ray Tracing Gems ch. 7), which never subtracts two nearly equal numbers.
    Returns the sorted roots and whether they exist.
    """
    found = disc >= 0
    q = -(b_half + dr.copysign(dr.safe_sqrt(disc), b_half))
    t0 = q / a
    t1 = dr.select(q != 0, c / q, t0)
    return dr.minimum(t0, t1), dr.maximum(t0, t1), found


def _sphere_uv(p: Array3f, r: Float) -> Array2f:
    phi = dr.atan2(p.y, p.x)
    phi = dr.select(phi < 0, phi + 2 * dr.pi, phi)
    theta = dr.safe_acos(p.z / r)
    return Array2f(phi * INV_TWO_PI, theta / dr.pi)


@dataclass
class SphereGroup(ShapeGroup):
    """Spheres of ``radius`` about the local origin."""

    radius: Float = None

    kind = "sphere"
    interval_fields = ("position", "radius")

    def bounds(self, n: int):
        r = np.abs(self._host("radius", n))
        return _padded(self._host("position", n), np.repeat(r[:, None], 3, axis=1))

    def interval(self, i, ray: Ray) -> Interval:
        # A sphere needs no rotation: intersect in world space.
        o = ray.o - self.value("position", i)
        return self.local_interval(i, o, ray.d)

    def local_interval(self, i, o, d):
        """``|o + t d|^2 = r^2`` for a unit ``d`` (so ``a = 1``)."""
        r = self.value("radius", i)
        b = dr.dot(o, d)
        c = dr.squared_norm(o) - r * r
        # disc/4 = b^2 - c = r^2 - |o - b d|^2: the second form does not cancel when the
        # sphere is far away (Ray Tracing Gems, ch. 7).
        l = dr.fma(d, -b, o)
        disc = r * r - dr.squared_norm(l)
        t0, t1, found = solve_quadratic(1.0, b, c, disc)
        return Interval(dr.select(found, t0, INF), dr.select(found, t1, -INF),
                        UInt32(0), UInt32(0))

    def surface(self, i, p, face, active, need_uv, need_dp=False, ray=None):
        c = _gather(Array3f, self.position, i, active)
        if ray is None:
            rel = p - c
        else:
            rel = self.hit_offset(i, ray, c, active)
            p = c + rel
        # No rotation needed. Normalised rather than divided by r: (p - c) / r is off by
        # the hit point's rounding, which a chain of refractions compounds (the glass
        # furnace test lost 8% of its energy that way).
        n = dr.normalize(rel)
        if not (need_uv or need_dp):
            return SurfaceGeometry(n, p=p)
        R = _gather(Matrix3f, self.rotation, i, active)
        sg = self._extras(n, i, R, transpose(R) @ rel, face, active, need_uv, need_dp)
        sg.p = p
        return sg

    def hit_offset(self, i, ray: Ray, c: Array3f, active) -> Array3f:
        """The hit point relative to the centre, ``p - c``, to the float's precision at
        the sphere's *radius* rather than at the hit's distance from the origin.

        ``ray(t) - c`` carries the rounding of ``t`` and of ``ray(t)``, both at the scale
        of ``|o - c|``: for a unit sphere 10^4 units away that is 2^-10 in float32, a
        normal off by 6e-4 rad and a visibly wrong highlight. Instead: the point of the
        ray's line closest to ``c`` is ``l = (o - c) - b d`` with ``b = (o - c) . d``;
        ``b``'s rounding error moves ``l`` only *along* ``d``, so projecting ``l`` onto
        the plane normal to ``d`` leaves it exact to the rounding of values of size
        ``r``. The hit is then ``l -+ sqrt(r^2 - |l|^2) d`` (near root before the closest
        point, far root after), every term of size ``r``. The unit sphere 10^4 away:
        normal error 1.5e-4 rad mean, 5.9e-4 max before, 1e-7 after
        (``tests/test_hard_cases.py::test_far_sphere_normals``).
        """
        r = _gather(Float, self.radius, i, active)
        o = ray.o - c
        b = dr.dot(o, ray.d)
        l = dr.fma(ray.d, -b, o)
        l = dr.fma(ray.d, -dr.dot(l, ray.d), l)
        h = dr.safe_sqrt(dr.fma(r, r, -dr.squared_norm(l)))
        # Which root: the hit's distance against the closest point's, -b (both rounded at
        # the same scale; where they are close, h is close to 0 and either sign serves).
        return dr.fma(ray.d, dr.select(ray.tmax < -b, -h, h), l)

    def local_dp(self, i, p, face, active):
        return sphere_dpdu_dpdv(p, _gather(Float, self.radius, i, active))

    def local_surface(self, i, p, face, active):
        r = _gather(Float, self.radius, i, active)
        return p / r, _sphere_uv(p, r)


@dataclass
class PlaneGroup(ShapeGroup):
    """The plane z = 0 (normal +z); as a solid, the half-space z <= 0."""

    kind = "plane"
    interval_fields = ("normal", "offset")

    def __post_init__(self):
        super().__post_init__()
        # World normal R e_z and offset n . position: the plane is {x : n . x = offset}.
        self.normal = Array3f(self.rotation[0][2], self.rotation[1][2], self.rotation[2][2])
        self.offset = dr.dot(self.normal, self.position)

    def interval(self, i, ray: Ray) -> Interval:
        n = self.value("normal", i)
        h = dr.dot(n, ray.o) - self.value("offset", i)  # signed height of the origin
        return self.local_interval(i, Array3f(0, 0, h), Array3f(0, 0, dr.dot(n, ray.d)))

    def local_interval(self, i, o, d):
        t = -o.z / d.z
        down = d.z < 0
        up = d.z > 0
        inside = o.z <= 0
        # Parallel to the plane: the whole line is inside or outside.
        t_in = dr.select(down, t, dr.select(up | inside, -INF, INF))
        t_out = dr.select(up, t, dr.select(down | inside, INF, -INF))
        return Interval(t_in, t_out, UInt32(0), UInt32(0))

    def surface(self, i, p, face, active, need_uv, need_dp=False, ray=None):
        n = _gather(Array3f, self.normal, i, active)
        if ray is not None:
            # ``ray(t)`` lies off the plane by the rounding of ``t d`` (2.4e-7 at 3 units
            # in float32); a light in the plane then sees ``cos(theta) = height / r``
            # with that height, not 0, and next to it r is small: 8e-5 of the peak
            # radiance on the floor beside a light lying on it ("light-on-surface",
            # 4e-14 in float64). Projected back onto the plane, the height is the
            # rounding of one subtraction of nearly equal numbers: 0 for an axis plane.
            p = dr.fma(n, _gather(Float, self.offset, i, active) - dr.dot(n, p), p)
        if not (need_uv or need_dp):
            return SurfaceGeometry(n, p=p)
        R, p_local = self._local(i, p, active)
        sg = self._extras(n, i, R, p_local, face, active, need_uv, need_dp)
        sg.p = p
        return sg

    def local_dp(self, i, p, face, active):
        return plane_dpdu_dpdv(p)

    def local_surface(self, i, p, face, active):
        return Array3f(0, 0, 1), Array2f(p.x, p.y)




@dataclass
class CylinderGroup(ShapeGroup):
    """Capped cylinders about z: ``x^2 + y^2 <= radius^2``, ``|z| <= height / 2``."""

    radius: Float = None
    height: Float = None

    kind = "cylinder"
    interval_fields = ("rotation", "position", "radius", "height")

    def bounds(self, n: int):
        """The box of the local box ``[-r, r]^2 x [-h/2, h/2]`` turned by ``R``:
        half extents ``|R| (r, r, h/2)``."""
        R = np.stack([np.stack([_host_column(self.rotation[r][c], n) for c in range(3)],
                               axis=-1) for r in range(3)], axis=-2)  # (n, 3, 3)
        r = np.abs(self._host("radius", n))
        local = np.stack([r, r, 0.5 * np.abs(self._host("height", n))], axis=-1)
        half = np.einsum("nij,nj->ni", np.abs(R), local)
        return _padded(self._host("position", n), half)

    def local_interval(self, i, o, d):
        r = self.value("radius", i)
        h2 = 0.5 * self.value("height", i)
        # ---- Infinite side: the same stable quadratic, in the xy plane ----
        a = dr.fma(d.x, d.x, d.y * d.y)
        b = dr.fma(o.x, d.x, o.y * d.y)
        c = dr.fma(o.x, o.x, o.y * o.y) - r * r
        lx, ly = dr.fma(d.x, -b / a, o.x), dr.fma(d.y, -b / a, o.y)
        disc = a * (r * r - dr.fma(lx, lx, ly * ly))
        s0, s1, found = solve_quadratic(a, b, c, disc)
        parallel = a == 0
        s0 = dr.select(parallel, dr.select(c <= 0, -INF, INF), dr.select(found, s0, INF))
        s1 = dr.select(parallel, dr.select(c <= 0, INF, -INF), dr.select(found, s1, -INF))
        # ---- Slab between the caps ----
        z0 = (-h2 - o.z) / d.z
        z1 = (h2 - o.z) / d.z
        flat = d.z == 0
        in_slab = dr.abs(o.z) <= h2
        swap = z0 > z1
        zin = dr.select(flat, dr.select(in_slab, -INF, INF), dr.minimum(z0, z1))
        zout = dr.select(flat, dr.select(in_slab, INF, -INF), dr.maximum(z0, z1))
        face_zin = dr.select(swap, UInt32(TOP), UInt32(BOTTOM))
        face_zout = dr.select(swap, UInt32(BOTTOM), UInt32(TOP))
        # ---- Intersection of the two intervals ----
        side_in = s0 >= zin
        side_out = s1 <= zout
        return Interval(
            dr.select(side_in, s0, zin), dr.select(side_out, s1, zout),
            dr.select(side_in, UInt32(SIDE), face_zin),
            dr.select(side_out, UInt32(SIDE), face_zout),
        )

    def local_dp(self, i, p, face, active):
        r = _gather(Float, self.radius, i, active)
        h = _gather(Float, self.height, i, active)
        return cylinder_dpdu_dpdv(p, r, h, face)

    def local_surface(self, i, p, face, active):
        r = _gather(Float, self.radius, i, active)
        h = _gather(Float, self.height, i, active)
        side = face == SIDE
        phi = dr.atan2(p.y, p.x)
        phi = dr.select(phi < 0, phi + 2 * dr.pi, phi)
        n_side = Array3f(p.x / r, p.y / r, 0)
        n_cap = Array3f(0, 0, dr.select(face == TOP, 1.0, -1.0))
        uv_side = Array2f(phi * INV_TWO_PI, p.z / h + 0.5)
        uv_cap = Array2f(p.x / (2 * r) + 0.5, p.y / (2 * r) + 0.5)
        return dr.select(side, n_side, n_cap), dr.select(side, uv_side, uv_cap)


GROUPS = {"sphere": SphereGroup, "plane": PlaneGroup, "cylinder": CylinderGroup}
