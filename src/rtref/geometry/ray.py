"""Rays, entry/exit intervals and the offset rule for secondary rays.

Every solid answers "where does this ray enter and leave me" with an :class:`Interval`;
the closest hit is the first interval end past the ray's origin. Keeping both ends is
what CSG needs (the report's chapter 8): it merges the intervals of two solids.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtref.core.backend import ULP, Array3f, Bool, Float, UInt32, dr

INF = float("inf")

# Relative size of the offset that moves a secondary ray's origin off its surface: the
# rounding error of a computed hit point grows with its magnitude, so the margin is
# ``RAY_EPSILON * (1 + max|p_i|)`` (Mitsuba uses the same form with 2^-21; the quadratic's
# error for a sphere 10^4 units away needs a little more headroom). In units of the
# backend's ULP (2^-24 in float32, 2^-53 in float64), so that it follows the precision
# switch: 2^-18 in float32, 2^-47 in float64.
RAY_EPSILON = 2.0**6 * ULP
# Shadow rays stop short of the light by this fraction of their length (2^-12 in float32).
SHADOW_EPSILON = 2.0**12 * ULP


@dataclass
class Ray:
    """A ray ``o + t d`` for ``t`` in ``(0, tmax)``; ``d`` is a unit vector (the sphere
    test relies on it, and ``t`` is then a distance)."""

    o: Array3f = field(default_factory=Array3f)
    d: Array3f = field(default_factory=Array3f)
    tmax: Float = field(default_factory=Float)

    def __call__(self, t: Float) -> Array3f:
        return dr.fma(self.d, t, self.o)


@dataclass
class Interval:
    """The part ``[t_in, t_out]`` of a ray's line inside a convex solid.

    ``t_in > t_out`` (or NaN) means the line misses it; an infinite end means the line
    never crosses the boundary on that side (a half-space). ``face_in``/``face_out`` say
    which face of the solid each end lies on (a cylinder has three).
    """

    t_in: Float = field(default_factory=Float)
    t_out: Float = field(default_factory=Float)
    face_in: UInt32 = field(default_factory=UInt32)
    face_out: UInt32 = field(default_factory=UInt32)

    def is_valid(self) -> Bool:
        return self.t_in <= self.t_out

    def first_hit(self, tmax: Float) -> tuple[Float, UInt32, Bool]:
        """The first boundary crossing in ``(0, tmax)``: ``(t, face, found)``."""
        use_in = self.t_in > 0
        t = dr.select(use_in, self.t_in, self.t_out)
        face = dr.select(use_in, self.face_in, self.face_out)
        found = self.is_valid() & (t > 0) & (t < tmax) & dr.isfinite(t)
        return t, face, found


def offset_origin(p: Array3f, n: Array3f, toward: Array3f) -> Array3f:
    """Move ``p`` off its surface to the side of ``n`` that ``toward`` points into.

    ``n`` is the geometric normal at ``p``. The margin scales with the magnitude of ``p``
    because so does the rounding error of a computed hit point.
    """
    margin = RAY_EPSILON * (1.0 + dr.max(dr.abs(p)))
    side = dr.select(dr.dot(n, toward) >= 0, 1.0, -1.0)
    return dr.fma(n, margin * side, p)


def spawn_ray(p: Array3f, n: Array3f, d: Array3f) -> Ray:
    """A secondary ray from surface point ``p`` along unit ``d``."""
    return Ray(offset_origin(p, n, d), d, Float(INF))


def spawn_ray_to(p: Array3f, n: Array3f, target: Array3f) -> tuple[Ray, Float]:
    """A shadow ray from ``p`` to ``target``; returns the ray (unit ``d``, ``tmax`` just
    short of the target) and the distance.

    ``d`` and the distance are those of ``p`` itself, not of the offset origin: the
    offset exists only so that the visibility test does not find ``p``'s own surface,
    and taken into the light's direction and inverse-square falloff it made them wrong by
    ``margin / dist`` (1% on the unit sphere 10^4 units away, where the margin is 0.04:
    f32-vs-f64 mean error 2.2e-3 before, see ``rtref.robustness.hard_cases``). The ray
    runs from the offset origin parallel to ``p -> target``, up to the point level with
    the target.
    """
    v = target - p
    dist = dr.norm(v)
    d = v / dist
    o = offset_origin(p, n, d)
    return Ray(o, d, dr.dot(target - o, d) * (1.0 - SHADOW_EPSILON)), dist
