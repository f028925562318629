"""Closest-hit and shadow queries over every primitive of a scene, for a whole wavefront.

The integrators only see :meth:`SceneGeometry.intersect` and
:meth:`SceneGeometry.occluded`; how primitives are looped stays here. A kind with a
handful of primitives is unrolled in Python (one straight-line block per primitive, the
fastest code for a small scene); a kind with many is scanned by a symbolic Dr.Jit loop
over its arrays, so kernel size and compile time stay flat. Either way every value comes
from a device array, so the kernel depends on the scene's structure only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtref.backend import Array2f, Array3f, Bool, Float, UInt32, dr
from rtref.geometry.ray import INF, Interval, Ray
from rtref.geometry.shapes import ShapeGroup

# Kinds with at most this many primitives are unrolled.
UNROLL_LIMIT = 16


@dataclass
class Hit:
    """The closest surface point along a ray.

    ``n`` is the geometric normal, pointing out of the solid; ``uv`` the surface
    coordinates of the scene format; ``material`` an index into the materials.
    """

    valid: Bool = field(default_factory=Bool)
    t: Float = field(default_factory=Float)
    p: Array3f = field(default_factory=Array3f)
    n: Array3f = field(default_factory=Array3f)
    uv: Array2f = field(default_factory=Array2f)
    material: UInt32 = field(default_factory=UInt32)


@dataclass
class _Best:
    t: Float
    kind: UInt32
    prim: UInt32
    face: UInt32


def _consider(best: _Best, iv: Interval, tmax: Float, kind: int, prim) -> _Best:
    t, face, found = iv.first_hit(tmax)
    closer = found & (t < best.t)
    return _Best(dr.select(closer, t, best.t), dr.select(closer, UInt32(kind), best.kind),
                 dr.select(closer, prim, best.prim), dr.select(closer, face, best.face))


class SceneGeometry:
    """All primitive groups of a scene (only the kinds present)."""

    def __init__(self, groups: list[ShapeGroup]):
        self.groups = [g for g in groups if g.count > 0]
        for g in self.groups:
            if g.count <= UNROLL_LIMIT:
                g.prepare()

    # ---- Closest hit ----
    def _scan(self, ray: Ray, active: Bool) -> _Best:
        best = _Best(dr.select(active, ray.tmax, 0.0), UInt32(0), UInt32(0), UInt32(0))
        for k, g in enumerate(self.groups):
            if g.count <= UNROLL_LIMIT:
                for i in range(g.count):
                    best = _consider(best, g.interval(i, ray), best.t, k, UInt32(i))
            else:
                best = self._loop(g, k, ray, best)
        return best

    @staticmethod
    def _loop(g: ShapeGroup, k: int, ray: Ray, best: _Best) -> _Best:
        i = UInt32(0)

        def body(i, best):
            return i + 1, _consider(best, g.interval(i, ray), best.t, k, i)

        _, best = dr.while_loop(
            (i, best), lambda i, best: i < g.count, body,
            labels=("i", "best"), label=f"rtref.scan_{g.kind}s", max_iterations=g.count)
        return best

    def intersect(self, ray: Ray, active: Bool, need_uv: bool = False) -> Hit:
        """Closest hit in ``(0, ray.tmax)`` for the lanes in ``active``; ``uv`` is
        computed only if ``need_uv`` (textures and bump maps), else left zero."""
        best = self._scan(ray, active)
        valid = active & (best.t < ray.tmax) & dr.isfinite(best.t)
        t = dr.select(valid, best.t, INF)
        p = ray(t)
        n, uv, mat = Array3f(0, 0, 1), Array2f(0, 0), UInt32(0)
        # ---- Surface of the primitive hit, computed once per kind ----
        for k, g in enumerate(self.groups):
            mask = valid & (best.kind == k) if len(self.groups) > 1 else valid
            nk, uvk = g.surface(best.prim, p, best.face, mask, need_uv)
            n = dr.select(mask, nk, n)
            if need_uv:
                uv = dr.select(mask, uvk, uv)
            mat = dr.select(mask, dr.gather(UInt32, g.material, best.prim, mask), mat)
        return Hit(valid, t, p, n, uv, mat)

    # ---- Shadow rays ----
    def occluded(self, ray: Ray, active: Bool) -> Bool:
        """Whether anything lies in ``(0, ray.tmax)`` along the ray (any hit, not the
        closest: no distances to compare)."""
        hit = Bool(False)
        for g in self.groups:
            if g.count <= UNROLL_LIMIT:
                for i in range(g.count):
                    hit |= g.interval(i, ray).first_hit(ray.tmax)[2]
            else:
                hit |= self._loop_any(g, ray, active)
        return active & hit

    @staticmethod
    def _loop_any(g: ShapeGroup, ray: Ray, active: Bool) -> Bool:
        def body(i, hit):
            return i + 1, hit | g.interval(i, ray).first_hit(ray.tmax)[2]

        _, hit = dr.while_loop(
            (UInt32(0), ~active), lambda i, hit: (i < g.count) & ~hit, body,
            labels=("i", "hit"), label=f"rtref.any_{g.kind}", max_iterations=g.count)
        return hit & active
