"""A bounding volume hierarchy over one group's primitives, and its traversal in a kernel.

The tree is built on the host (:mod:`rtref.geometry.bvh_build`: binned SAH, nodes in
depth-first order with skip links, eight 32-bit words a node).

Traversal is stackless (Smits, "Efficiency issues for ray tracing", 1998: a threaded
tree): the loop state is the node index, the leaf slots still to test and the best hit;
a box that is hit is entered (next node), one that is missed is skipped (its ``miss``).
An iteration is one box test or one leaf slot's primitive test per lane, each in a
branch that a SIMD packet skips when none of its lanes needs it. A leaf slot indexes
the group's leaf-ordered copy where it keeps one (triangles), else ``order``. Visiting
the nearer child first (miss links per ray octant, 64-byte nodes) was measured 10-20 %
slower on the displaced sphere seen along +x, 37 % faster seen along -x (closest hits,
10^6 triangles), and over the memory goal. No per-lane stack: in Dr.Jit 1.5's LLVM
backend a write to local memory (``dr.alloc_local``) inside a loop, at an index that is
a loop variable the same iteration then updates, lands at the updated index (masked or
not), and a stack traversal measured slower (README, "Meshes and the BVH"). The loop
body is the same for every tree: the kernel depends on the scene's structure only.
``benchmarks/bvh_traversal.py`` counts the iterations per ray (``count``).
Bounds are float32, rounded outwards, in both precisions; the slab test widens its far
distance by ``1 + 2 gamma_3`` (Ize, "Robust BVH ray traversal", JCGT 2013) so that
rounding never culls a box the ray touches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtref.core.backend import (
    ULP,
    Array3f,
    Array4f32,
    Bool,
    Float,
    Float32,
    UInt32,
    dr,
    from_numpy,
)
from rtref.geometry.bvh_build import COUNT_BITS, END, HostBVH, build_host
from rtref.geometry.ray import Ray

__all__ = ["BVH"]


class BVH:
    """A group's tree on the device: ``nodes`` (8 words a node, float32 bit patterns)
    and ``order`` (primitive index per leaf slot)."""

    def __init__(self, host: HostBVH):
        self.host = host
        self.node_count = len(host.nodes)
        self.nodes = from_numpy(Float32, host.nodes.view(np.float32))
        self.order = from_numpy(UInt32, host.order)
        # The group's own copy of its primitives in leaf order, where it keeps one.
        self.leaves = None

    @classmethod
    def build(cls, lo: np.ndarray, hi: np.ndarray) -> BVH:
        return cls(build_host(lo, hi))

    def device_bytes(self) -> int:
        leaves = 0 if self.leaves is None else dr.width(self.leaves) * dr.itemsize_v(
            self.leaves)
        return 4 * (dr.width(self.nodes) + dr.width(self.order)) + leaves

    # ---- Traversal ----
    def _box(self, node: UInt32, ray: Ray, inv_d: Array3f, t_best: Float):
        a = dr.gather(Array4f32, self.nodes, 2 * node)
        b = dr.gather(Array4f32, self.nodes, 2 * node + 1)
        t0 = (Array3f(a.x, a.y, a.z) - ray.o) * inv_d
        t1 = (Array3f(b.x, b.y, b.z) - ray.o) * inv_d
        near = dr.max(dr.minimum(t0, t1))
        far = dr.min(dr.maximum(t0, t1)) * _WIDEN
        hit = (near <= far) & (far > 0) & (near < t_best)
        info = dr.reinterpret_array(UInt32, b.w)
        miss = dr.reinterpret_array(UInt32, a.w)
        return hit, info >> COUNT_BITS, info & ((1 << COUNT_BITS) - 1), miss

    def _walk(self, ray: Ray, inv_d: Array3f, t_best: Float, cursor: _Cursor) -> _Cursor:
        """One box test for the lanes with no leaf slot pending: a hit inner node is
        entered, a hit leaf's slots become pending (its miss link is the next node), a
        missed box is skipped."""
        def box(cursor, t_best):
            hit, first, count, miss = self._box(cursor.node, ray, inv_d, t_best)
            leaf = hit & (count > 0)
            return _Cursor(dr.select(hit & (count == 0), cursor.node + 1, miss),
                           dr.select(leaf, first, cursor.slot),
                           dr.select(leaf, first + count, cursor.end))

        at_node = (cursor.slot == cursor.end) & (cursor.node != END)
        return dr.if_stmt((cursor, t_best), at_node, box, lambda cursor, t_best: cursor,
                          arg_labels=("cursor", "t_best"), label="rtref.bvh_box")

    def closest(self, ray: Ray, active: Bool, best, t_of, consider, label: str,
                count: bool = False):
        """Closest hit for the lanes in ``active``: ``consider(best, slot, active)``
        tests the primitive in leaf slot ``slot`` (a per-lane index; its primitive is
        :meth:`prim`) and returns the updated ``best``; ``t_of(best)`` is its distance,
        which culls farther boxes. ``count``: return ``(best, steps)`` instead, with
        each lane's number of iterations (benchmarks; the kernel differs).

        Each iteration is one box test (lanes between leaves) and one primitive test
        (lanes inside a leaf), each skipped when no lane of the SIMD packet needs it:
        a leaf of ``k`` primitives costs ``k`` iterations, an inner node one, instead of
        every node paying for ``LEAF_MAX`` masked primitive tests."""
        inv_d = _inverse(ray.d)

        def body(cursor, best, steps):
            cursor = self._walk(ray, inv_d, t_of(best), cursor)
            pending = cursor.slot < cursor.end
            best = dr.if_stmt((best, cursor.slot), pending,
                              lambda best, slot: consider(best, slot, pending),
                              lambda best, slot: best, arg_labels=("best", "slot"),
                              label=f"{label}_prim")
            cursor.slot += dr.select(pending, UInt32(1), UInt32(0))
            return cursor, best, _step(steps)

        _, best, steps = dr.while_loop(
            (_Cursor.start(active, ray), best, _steps(count, ray)),
            lambda cursor, best, steps: cursor.busy(), body,
            labels=("cursor", "best", "steps"), label=label)
        return (best, steps) if count else best

    def any_hit(self, ray: Ray, active: Bool, test, label: str, count: bool = False):
        """Whether ``test(slot, active)`` is true for any leaf slot whose box the ray
        (``(0, ray.tmax)``) meets; stops a lane at its first. ``count``: as for
        :meth:`closest`."""
        inv_d = _inverse(ray.d)

        def body(cursor, found, steps):
            cursor = self._walk(ray, inv_d, ray.tmax, cursor)
            pending = cursor.slot < cursor.end
            found = dr.if_stmt((found, cursor.slot), pending,
                               lambda found, slot: found | (pending & test(slot, pending)),
                               lambda found, slot: found, arg_labels=("found", "slot"),
                               label=f"{label}_prim")
            cursor.slot += dr.select(pending, UInt32(1), UInt32(0))
            return cursor, found, _step(steps)

        _, found, steps = dr.while_loop(
            (_Cursor.start(active, ray), Bool(False), _steps(count, ray)),
            lambda cursor, found, steps: cursor.busy() & ~found, body,
            labels=("cursor", "found", "steps"), label=label)
        return (found & active, steps) if count else found & active

    def prim(self, slot: UInt32, active: Bool) -> UInt32:
        """The primitive in leaf slot ``slot``."""
        return dr.gather(UInt32, self.order, slot, active)


@dataclass
class _Cursor:
    """Where a lane's traversal stands: the next node to test, and the leaf slots
    ``[slot, end)`` still to test before it."""

    node: UInt32
    slot: UInt32
    end: UInt32

    @staticmethod
    def start(active: Bool, ray: Ray) -> _Cursor:
        # As wide as the rays: a loop's branches take their width from their condition,
        # which depends on the cursor alone (``active`` may be one value for all).
        zero = dr.zeros(UInt32, dr.width(ray))
        return _Cursor(dr.select(active, zero, UInt32(END)), zero, UInt32(zero))

    def busy(self) -> Bool:
        return (self.node != END) | (self.slot < self.end)


def _steps(count: bool, ray: Ray):
    """A loop's iteration counter where ``count``, else None (no loop variable: the
    kernel is the one without the counter)."""
    return dr.zeros(UInt32, dr.width(ray)) if count else None


def _step(steps):
    return None if steps is None else steps + 1


# (1 + 2 gamma_3), gamma_n = n u / (1 - n u) with u the unit roundoff: the far distance's
# relative error bound in the slab test (Ize 2013).
_WIDEN = 1.0 + 2.0 * (3 * ULP / (1 - 3 * ULP))


def _inverse(d: Array3f) -> Array3f:
    """``1 / d``, with a zero component (an axis-parallel ray) as 1 / (+-tiny): a finite
    stand-in for infinity, so that ``0 * inf`` never makes a NaN at a box face."""
    tiny = 1e-30 if Float is Float32 else 1e-300
    return 1.0 / dr.select(d == 0, dr.copysign(tiny, d), d)
