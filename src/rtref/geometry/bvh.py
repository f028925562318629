"""A bounding volume hierarchy over one group's primitives, and its traversal in a kernel.

Build: top-down binned SAH (Wald, "On fast construction of SAH-based bounding volume
hierarchies", 2007), one tree level at a time so that every step is a NumPy operation
over all primitives of that level (no Python loop over nodes): per node and axis the
centroids fall into ``BINS`` bins; the split minimises ``C_trav + (A_L N_L + A_R N_R) / A``
against the leaf's cost ``N``. A node whose centroids coincide is split at its median.

Layout: the nodes in depth-first order, eight 32-bit words each, gathered as two float4
packets: ``(lo.xyz, miss)`` and ``(hi.xyz, first * 16 + count)``. ``count`` 0 is an
inner node, whose first child is the next node. ``miss`` is the node after its subtree.

Traversal is stackless (Smits, "Efficiency issues for ray tracing", 1998: a threaded
tree): the loop state is the node index and the best hit; a box that is hit is entered
(next node), one that is missed is skipped (its ``miss``). No per-lane stack, which
Dr.Jit's LLVM backend has mishandled in loops (masked writes to local memory), and the
loop body is the same for every tree: the kernel depends on the scene's structure only.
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
from rtref.geometry.ray import Ray

BINS = 16
SAH_MIN = 64  # nodes of more primitives are split by the SAH, smaller ones at the middle
LEAF_MAX = 4  # primitives per leaf; the traversal tests this many, masked
END = 0xFFFFFFFF  # the miss link past the last node
_COUNT_BITS = 4


@dataclass
class HostBVH:
    """The built tree on the host: ``nodes`` (M, 8) uint32 words (see the module
    docstring), ``order`` (N,) the primitives in leaf order."""

    nodes: np.ndarray
    order: np.ndarray

    @property
    def lo(self) -> np.ndarray:
        return self.nodes[:, 0:3].view(np.float32)

    @property
    def hi(self) -> np.ndarray:
        return self.nodes[:, 4:7].view(np.float32)

    @property
    def miss(self) -> np.ndarray:
        return self.nodes[:, 3]

    @property
    def first(self) -> np.ndarray:
        return self.nodes[:, 7] >> _COUNT_BITS

    @property
    def count(self) -> np.ndarray:
        return self.nodes[:, 7] & ((1 << _COUNT_BITS) - 1)


def _area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    e = np.maximum(hi - lo, 0.0)
    return e[..., 0] * e[..., 1] + e[..., 1] * e[..., 2] + e[..., 2] * e[..., 0]


def _outward32(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """float32 bounds that contain the float64 ones."""
    lo32, hi32 = lo.astype(np.float32), hi.astype(np.float32)
    lo32 = np.where(lo32 > lo, np.nextafter(lo32, np.float32(-np.inf)), lo32)
    hi32 = np.where(hi32 < hi, np.nextafter(hi32, np.float32(np.inf)), hi32)
    return lo32, hi32


def build_host(lo: np.ndarray, hi: np.ndarray, leaf_max: int = LEAF_MAX,
               max_bins: int = BINS) -> HostBVH:
    """Binned-SAH BVH of the boxes ``lo``, ``hi`` ((N, 3) each, N >= 1)."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    n = len(lo)
    if n == 0 or lo.shape != hi.shape or lo.shape[1:] != (3,):
        raise ValueError(f"BVH of {lo.shape} and {hi.shape} boxes: expected (N, 3), N >= 1")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
        raise ValueError("BVH: every primitive needs finite bounds with lo <= hi")
    if n >= 1 << (32 - _COUNT_BITS):
        raise ValueError(f"BVH of {n} primitives: at most {(1 << (32 - _COUNT_BITS)) - 1}")
    # float32 columns for the binning (half the memory traffic of float64; the SAH only
    # ranks splits, the stored bounds come from the float64 ones).
    cols = [np.ascontiguousarray(a[:, c], np.float32) for a in (lo, hi) for c in range(3)]
    cent = [0.5 * (cols[c] + cols[c + 3]) for c in range(3)]
    order = np.arange(n, dtype=np.int64)
    # Per node, by breadth-first id: bounds, children (-1: leaf), first, count.
    n_lo, n_hi, left, right, first, count = [], [], [], [], [], []
    levels: list[np.ndarray] = []
    act_start, act_count = np.array([0]), np.array([n])
    next_id = 0
    while len(act_start):
        A = len(act_start)
        ids = np.arange(next_id, next_id + A)
        next_id += A
        levels.append(ids)
        # ---- Positions of this level's primitives, and which node each is in ----
        total = int(act_count.sum())
        seg_begin = np.cumsum(act_count) - act_count
        s = np.repeat(np.arange(A), act_count)
        rank = np.arange(total) - seg_begin[s]
        pr = order[act_start[s] + rank]
        # ---- Node bounds (float64) and centroid bounds, by segment ----
        n_lo.append(np.minimum.reduceat(lo[pr], seg_begin, axis=0))
        n_hi.append(np.maximum.reduceat(hi[pr], seg_begin, axis=0))
        c = [x[pr] for x in cent]
        box = [x[pr] for x in cols]
        first.append(act_start)
        if A and act_count.max() <= leaf_max:
            count.append(act_count)
            left.append(np.full(A, -1))
            right.append(np.full(A, -1))
            break
        # ---- Centroid bounds per node and axis ----
        c_lo = np.stack([np.minimum.reduceat(c[k], seg_begin) for k in range(3)], axis=1)
        c_ext = np.stack([np.maximum.reduceat(c[k], seg_begin) for k in range(3)],
                         axis=1) - c_lo
        # Small nodes split at the middle of their longest centroid axis; binning them
        # costs more than the quality it buys.
        best_axis = np.argmax(c_ext, axis=1)
        best_mid = c_lo[np.arange(A), best_axis] + 0.5 * c_ext[np.arange(A), best_axis]
        best_cost = np.where(c_ext.max(axis=1) > 0, 0.0, np.inf)
        sah = act_count > SAH_MIN
        binned = _sah(sah, s, c, box, c_lo, c_ext, act_count, max_bins, best_axis,
                      best_cost) if sah.any() else None
        # ---- Leaf or split ----
        # The traversal tests LEAF_MAX primitives per leaf whatever its count, so a node
        # that fits is always a leaf.
        leaf = act_count <= leaf_max
        median = ~leaf & ~np.isfinite(best_cost)  # centroids coincide
        count.append(np.where(leaf, act_count, 0))
        # ---- Partition the split nodes' primitives, stably, left side first ----
        split = ~leaf
        ps = split[s]
        go_left = np.choose(best_axis[s], c) < best_mid[s]
        if binned is not None:
            sel, b_axes, axis_p, split_p = binned
            go_left[sel] = np.choose(axis_p, b_axes) <= split_p
        go_left = np.where(median[s], rank < (act_count[s] // 2), go_left)
        # A plane that rounding put outside the centroids' range leaves a side empty:
        # those nodes too are split at the median, so that every level makes progress.
        n_left = np.bincount(s, weights=go_left, minlength=A)
        empty = ~leaf & ((n_left == 0) | (n_left == act_count))
        go_left = np.where(empty[s], rank < (act_count[s] // 2), go_left)
        gl = go_left.astype(np.int64)
        csum = np.cumsum(gl) - gl
        left_before = csum - csum[seg_begin][s]
        n_left = np.bincount(s, weights=gl, minlength=A).astype(np.int64)
        new_pos = act_start[s] + np.where(go_left, left_before,
                                          n_left[s] + rank - left_before)
        order[new_pos[ps]] = pr[ps]
        # ---- Children: the next level ----
        sp = np.nonzero(split)[0]
        k = len(sp)
        ch = next_id + np.arange(2 * k).reshape(k, 2)
        lc = np.full(A, -1)
        rc = np.full(A, -1)
        lc[sp], rc[sp] = ch[:, 0], ch[:, 1]
        left.append(lc)
        right.append(rc)
        act_start = np.stack([act_start[sp], act_start[sp] + n_left[sp]], axis=1).ravel()
        act_count = np.stack([n_left[sp], act_count[sp] - n_left[sp]], axis=1).ravel()
    return _layout(np.concatenate(n_lo), np.concatenate(n_hi), np.concatenate(left),
                   np.concatenate(right), np.concatenate(first), np.concatenate(count),
                   levels, order)


def _sah(sah, s, c, box, c_lo, c_ext, count, max_bins, best_axis, best_cost):
    """Binned SAH for the nodes in ``sah`` (a mask over this level's nodes): sets their
    ``best_axis`` and ``best_cost`` in place (inf: no split, the centroids coincide) and
    returns which primitives are theirs, and per such primitive its bins, best axis and
    split bin (it goes left if its bin on that axis is at most the split)."""
    nodes = np.nonzero(sah)[0]
    A = len(nodes)
    sel = sah[s]
    sb = (np.cumsum(sah) - 1)[s[sel]]
    cb, boxb, cnt_node = [x[sel] for x in c], [x[sel] for x in box], count[nodes]
    bins = max_bins
    cost_best = np.full(A, np.inf)
    axis_best = np.zeros(A, np.int64)
    split_best = np.zeros(A, np.int64)
    b_axes = []
    for axis in range(3):
        lo, ext = c_lo[nodes, axis], c_ext[nodes, axis]
        scale = np.where(ext > 0, bins / np.where(ext > 0, ext, 1), 0).astype(np.float32)
        b = np.minimum(((cb[axis] - lo[sb]) * scale[sb]).astype(np.int64), bins - 1)
        b_axes.append(b)
        key = sb * bins + b
        cnt = np.bincount(key, minlength=A * bins).reshape(A, bins)
        blo = np.empty((A, bins, 3), np.float32)
        bhi = np.empty((A, bins, 3), np.float32)
        for d in range(3):
            x = np.full(A * bins, np.inf, np.float32)
            np.minimum.at(x, key, boxb[d])
            blo[:, :, d] = x.reshape(A, bins)
            x = np.full(A * bins, -np.inf, np.float32)
            np.maximum.at(x, key, boxb[d + 3])
            bhi[:, :, d] = x.reshape(A, bins)
        # Left of split j: bins 0..j; right: j+1..bins-1.
        l_lo = np.minimum.accumulate(blo, axis=1)[:, :-1]
        l_hi = np.maximum.accumulate(bhi, axis=1)[:, :-1]
        r_lo = np.minimum.accumulate(blo[:, ::-1], axis=1)[:, ::-1][:, 1:]
        r_hi = np.maximum.accumulate(bhi[:, ::-1], axis=1)[:, ::-1][:, 1:]
        n_l = np.cumsum(cnt, axis=1)[:, :-1]
        n_r = cnt_node[:, None] - n_l
        with np.errstate(invalid="ignore"):
            cost = np.where((n_l > 0) & (n_r > 0),
                            _area(l_lo, l_hi) * n_l + _area(r_lo, r_hi) * n_r, np.inf)
        j = np.argmin(cost, axis=1)
        cj = cost[np.arange(A), j]
        better = cj < cost_best
        cost_best = np.where(better, cj, cost_best)
        axis_best = np.where(better, axis, axis_best)
        split_best = np.where(better, j, split_best)
    best_axis[nodes] = axis_best
    best_cost[nodes] = cost_best
    return sel, b_axes, axis_best[sb], split_best[sb]


def _layout(lo, hi, left, right, first, count, levels, order) -> HostBVH:
    """Depth-first order (left child first) with miss links, packed."""
    m = len(lo)
    size = np.ones(m, np.int64)
    for ids in reversed(levels):  # subtree sizes, bottom up
        inner = ids[left[ids] >= 0]
        size[inner] = 1 + size[left[inner]] + size[right[inner]]
    pre = np.zeros(m, np.int64)
    for ids in levels:  # depth-first positions, top down
        inner = ids[left[ids] >= 0]
        pre[left[inner]] = pre[inner] + 1
        pre[right[inner]] = pre[inner] + 1 + size[left[inner]]
    miss = pre + size
    nodes = np.zeros((m, 8), np.uint32)
    lo32, hi32 = _outward32(lo, hi)
    nodes[pre, 0:3] = lo32.view(np.uint32)
    nodes[pre, 4:7] = hi32.view(np.uint32)
    nodes[pre, 3] = np.where(miss >= m, END, miss).astype(np.uint32)
    nodes[pre, 7] = ((first << _COUNT_BITS) | count).astype(np.uint32)
    return HostBVH(nodes, order.astype(np.uint32))


class BVH:
    """A group's tree on the device: ``nodes`` (8 words a node, float32 bit patterns)
    and ``order`` (primitive index per leaf slot)."""

    def __init__(self, host: HostBVH):
        self.host = host
        self.node_count = len(host.nodes)
        self.nodes = from_numpy(Float32, host.nodes.view(np.float32))
        self.order = from_numpy(UInt32, host.order)

    @classmethod
    def build(cls, lo: np.ndarray, hi: np.ndarray) -> BVH:
        return cls(build_host(lo, hi))

    def device_bytes(self) -> int:
        return 4 * (dr.width(self.nodes) + dr.width(self.order))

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
        return hit, info >> _COUNT_BITS, info & ((1 << _COUNT_BITS) - 1), miss

    def closest(self, ray: Ray, active: Bool, best, t_of, consider, label: str):
        """Closest hit for the lanes in ``active``: ``consider(best, prim, active)``
        tests primitive ``prim`` (a per-lane index) and returns the updated ``best``;
        ``t_of(best)`` is its distance, which culls farther boxes."""
        inv_d = _inverse(ray.d)

        def body(node, best):
            hit, first, count, miss = self._box(node, ray, inv_d, t_of(best))
            leaf = hit & (count > 0)
            for j in range(LEAF_MAX):
                m = leaf & (count > j)
                prim = dr.gather(UInt32, self.order, first + j, m)
                best = consider(best, prim, m)
            return dr.select(hit & (count == 0), node + 1, miss), best

        start = dr.select(active, UInt32(0), UInt32(END))
        _, best = dr.while_loop((start, best), lambda node, best: node != END, body,
                                labels=("node", "best"), label=label)
        return best

    def any_hit(self, ray: Ray, active: Bool, test, label: str) -> Bool:
        """Whether ``test(prim, active)`` is true for any primitive whose box the ray
        (``(0, ray.tmax)``) meets; stops a lane at its first."""
        inv_d = _inverse(ray.d)

        def body(node, found):
            hit, first, count, miss = self._box(node, ray, inv_d, ray.tmax)
            leaf = hit & (count > 0)
            for j in range(LEAF_MAX):
                m = leaf & (count > j)
                prim = dr.gather(UInt32, self.order, first + j, m)
                found |= m & test(prim, m)
            return dr.select(hit & (count == 0), node + 1, miss), found

        _, found = dr.while_loop(
            (dr.select(active, UInt32(0), UInt32(END)), Bool(False)),
            lambda node, found: (node != END) & ~found, body,
            labels=("node", "found"), label=label)
        return found & active


# (1 + 2 gamma_3), gamma_n = n u / (1 - n u) with u the unit roundoff: the far distance's
# relative error bound in the slab test (Ize 2013).
_WIDEN = 1.0 + 2.0 * (3 * ULP / (1 - 3 * ULP))


def _inverse(d: Array3f) -> Array3f:
    """``1 / d``, with a zero component (an axis-parallel ray) as 1 / (+-tiny): a finite
    stand-in for infinity, so that ``0 * inf`` never makes a NaN at a box face."""
    tiny = 1e-30 if Float is Float32 else 1e-300
    return 1.0 / dr.select(d == 0, dr.copysign(tiny, d), d)
