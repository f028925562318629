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

from rtref.core.backend import Array2f, Array3f, Bool, Float, UInt32, dr
from rtref.geometry.bvh import BVH
from rtref.geometry.csg import AS_IS, FACE_AWAY, FACE_RAY, CSGSolid
from rtref.geometry.ray import INF, Interval, Ray
from rtref.geometry.shapes import ShapeGroup, _gather

# Kinds with at most this many primitives are unrolled; a bounded kind with more is
# searched through a BVH (rtref.geometry.bvh), an unbounded one (planes) by a loop.
# The switch point, measured (path, spheres on a floor, 128x96, 16 spp, depth 4, LLVM,
# 2 cores of a Zen 5 machine, frozen passes; ns/sample unrolled vs BVH, two runs):
# N=8 92-100 vs 111-116, N=12 115-125 vs 121-132, N=16 136-147 vs 131-136, N=24
# 195-218 vs 156-165. (Before passes were frozen, on an AVX2 machine, N=16 was 612 vs
# 694: each pass's tracing, larger for the BVH's loops, had moved it up.)
UNROLL_LIMIT = 12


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
    dp_du: Array3f = field(default_factory=Array3f)  # zero unless asked for
    dp_dv: Array3f = field(default_factory=Array3f)
    # Shading normal: interpolated from a mesh's vertex normals, else ``n``. Offsets
    # and sidedness use ``n``.
    ns: Array3f = None

    def __post_init__(self):
        if self.ns is None:
            self.ns = self.n


@dataclass
class _Best:
    t: Float
    kind: UInt32
    prim: UInt32
    face: UInt32
    orient: UInt32  # AS_IS for a primitive, else how a CSG solid turns the normal


def _closer(best: _Best, found: Bool, t: Float, kind: int, prim, face, orient) -> _Best:
    closer = found & (t < best.t)
    return _Best(dr.select(closer, t, best.t), dr.select(closer, UInt32(kind), best.kind),
                 dr.select(closer, prim, best.prim), dr.select(closer, face, best.face),
                 dr.select(closer, orient, best.orient))


def _consider(best: _Best, iv: Interval, tmax: Float, kind: int, prim) -> _Best:
    t, face, found = iv.first_hit(tmax)
    return _closer(best, found, t, kind, prim, face, UInt32(AS_IS))


def _interval(g: ShapeGroup, i, ray: Ray, frame) -> Interval:
    return g.interval(i, ray) if frame is None else g.interval(i, ray, frame)


class SceneGeometry:
    """All primitive groups of a scene (only the kinds present) and its CSG solids.

    In each group the first ``free[k]`` primitives are rendered on their own; the rest
    are CSG leaves, reached only through ``solids``.
    """

    def __init__(self, groups: list[ShapeGroup], free: list[int] | None = None,
                 solids: list[CSGSolid] | None = None):
        keep = [k for k, g in enumerate(groups) if g.count > 0]
        self.groups = [groups[k] for k in keep]
        self.free = [(free[k] if free is not None else groups[k].count) for k in keep]
        remap = {old: new for new, old in enumerate(keep)}
        self.solids = solids or []
        for solid in self.solids:
            solid.leaves = [(remap[k], i) for k, i in solid.leaves]
        # ---- A BVH per bounded kind with many free primitives ----
        self.bvh: list[BVH | None] = [
            BVH.build(*g.bounds(n)) if n > UNROLL_LIMIT and g.bounds is not None else None
            for g, n in zip(self.groups, self.free, strict=True)]
        for g, bvh in zip(self.groups, self.bvh, strict=True):
            if bvh is not None and hasattr(g, "leaf_data"):
                bvh.leaves = g.leaf_data(bvh.host.order)
        for k, g in enumerate(self.groups):
            unrolled = range(self.free[k]) if self.free[k] <= UNROLL_LIMIT else range(0)
            leaves = [i for s in self.solids for kk, i in s.leaves if kk == k]
            g.prepare(list(unrolled) + leaves)

    # ---- Closest hit ----
    def _scan(self, ray: Ray, active: Bool) -> _Best:
        best = _Best(dr.select(active, ray.tmax, 0.0), UInt32(0), UInt32(0), UInt32(0),
                     UInt32(AS_IS))
        for k, g in enumerate(self.groups):
            n = self.free[k]
            frame = g.ray_data(ray)
            if n <= UNROLL_LIMIT:
                for i in range(n):
                    best = _consider(best, _interval(g, i, ray, frame), best.t, k, UInt32(i))
            elif self.bvh[k] is not None:
                best = self._traverse(g, k, ray, active, frame, best)
            else:
                best = self._loop(g, k, n, ray, best)
        # ---- CSG solids: the first event where membership changes ----
        for solid in self.solids:
            for ev in solid.events(self.groups, ray):
                k, i = solid.leaves[ev.leaf]
                found = ev.boundary & (ev.t > 0)
                orient = dr.select(ev.entering, UInt32(FACE_RAY), UInt32(FACE_AWAY))
                best = _closer(best, found, ev.t, k, UInt32(i), ev.face, orient)
        return best

    def _traverse(self, g: ShapeGroup, k: int, ray: Ray, active: Bool, frame,
                  best: _Best) -> _Best:
        bvh = self.bvh[k]
        first_hit = self._slot_hit(g, bvh, ray, frame)

        # ``best.prim`` holds the leaf slot during the traversal, the primitive after.
        def consider(best, slot, m):
            t, face, found = first_hit(slot, m, best.t)
            return _closer(best, found & m, t, k, slot, face, UInt32(AS_IS))

        best = bvh.closest(ray, active, best, lambda b: b.t, consider,
                           label=f"rtref.bvh_{g.kind}s")
        mine = active & (best.kind == k) & (best.t < ray.tmax)
        best.prim = dr.select(mine, bvh.prim(best.prim, mine), best.prim)
        return best

    @staticmethod
    def _slot_hit(g: ShapeGroup, bvh: BVH, ray: Ray, frame):
        """``first_hit(slot, active, tmax)``: the first hit in ``(0, tmax)`` on the
        primitive in a leaf slot, ``(t, face, found)``, from the group's leaf-ordered copy
        where it has one, else through the slot's index."""
        if bvh.leaves is not None:
            return lambda slot, m, tmax: g.leaf_hit(bvh.leaves, slot, frame, tmax, m)
        return lambda slot, m, tmax: _interval(g, bvh.prim(slot, m), ray, frame).first_hit(tmax)

    @staticmethod
    def _loop(g: ShapeGroup, k: int, n: int, ray: Ray, best: _Best) -> _Best:
        i = UInt32(0)

        def body(i, best):
            return i + 1, _consider(best, g.interval(i, ray), best.t, k, i)

        _, best = dr.while_loop(
            (i, best), lambda i, best: i < n, body,
            labels=("i", "best"), label=f"rtref.scan_{g.kind}s", max_iterations=n)
        return best

    def intersect(self, ray: Ray, active: Bool, need_uv: bool = False,
                  need_dp: bool = False) -> Hit:
        """Closest hit in ``(0, ray.tmax)`` for the lanes in ``active``. ``uv`` is computed
        only if ``need_uv`` (textures), ``dp_du``/``dp_dv`` only if ``need_dp`` (bump maps);
        otherwise they stay zero."""
        best = self._scan(ray, active)
        valid = active & (best.t < ray.tmax) & dr.isfinite(best.t)
        t = dr.select(valid, best.t, INF)
        p = ray(t)
        need_uv |= need_dp
        n, uv, mat = Array3f(0, 0, 1), Array2f(0, 0), UInt32(0)
        ns = None  # only where a kind has its own shading normals
        p_kind = Array3f(p)  # the hit point as the primitive's kind recomputes it
        hit_ray = Ray(ray.o, ray.d, t)
        du, dv = Array3f(0.0), Array3f(0.0)
        # ---- Surface of the primitive hit, computed once per kind ----
        for k, g in enumerate(self.groups):
            mask = valid & (best.kind == k) if len(self.groups) > 1 else valid
            sg = g.surface(best.prim, p, best.face, mask, need_uv, need_dp, hit_ray)
            if sg.ns is not None or ns is not None:
                ns = dr.select(mask, sg.n if sg.ns is None else sg.ns, n if ns is None else ns)
            n = dr.select(mask, sg.n, n)
            if sg.p is not None:
                p_kind = dr.select(mask, sg.p, p_kind)
            if need_uv:
                uv = dr.select(mask, sg.uv, uv)
            if need_dp:
                du, dv = dr.select(mask, sg.dp_du, du), dr.select(mask, sg.dp_dv, dv)
            mat = dr.select(mask, _gather(UInt32, g.material, best.prim, mask), mat)
        if self.solids:
            # A CSG boundary's normal faces out of its solid (see rtref.geometry.csg).
            dn = dr.dot(n, ray.d)
            flip = ((best.orient == FACE_RAY) & (dn > 0)) | ((best.orient == FACE_AWAY) & (dn < 0))
            n = dr.select(flip, -n, n)
            if ns is not None:
                ns = dr.select(flip, -ns, ns)
        return Hit(valid, t, p_kind, n, uv, mat, du, dv, ns)

    # ---- Shadow rays ----
    def occluded(self, ray: Ray, active: Bool) -> Bool:
        """Whether anything lies in ``(0, ray.tmax)`` along the ray (any hit, not the
        closest: no distances to compare)."""
        hit = Bool(False)
        for k, g in enumerate(self.groups):
            n = self.free[k]
            frame = g.ray_data(ray)
            if n <= UNROLL_LIMIT:
                for i in range(n):
                    hit |= _interval(g, i, ray, frame).first_hit(ray.tmax)[2]
            elif self.bvh[k] is not None:
                first_hit = self._slot_hit(g, self.bvh[k], ray, frame)

                def test(slot, m, first_hit=first_hit):
                    return first_hit(slot, m, ray.tmax)[2]

                hit |= self.bvh[k].any_hit(ray, active & ~hit, test,
                                           label=f"rtref.bvh_any_{g.kind}")
            else:
                hit |= self._loop_any(g, n, ray, active)
        for solid in self.solids:
            for ev in solid.events(self.groups, ray):
                hit |= ev.boundary & (ev.t > 0) & (ev.t < ray.tmax)
        return active & hit

    @staticmethod
    def _loop_any(g: ShapeGroup, n: int, ray: Ray, active: Bool) -> Bool:
        def body(i, hit):
            return i + 1, hit | g.interval(i, ray).first_hit(ray.tmax)[2]

        _, hit = dr.while_loop(
            (UInt32(0), ~active), lambda i, hit: (i < n) & ~hit, body,
            labels=("i", "hit"), label=f"rtref.any_{g.kind}", max_iterations=n)
        return hit & active
