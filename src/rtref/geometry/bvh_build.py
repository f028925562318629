"""The BVH's build on the host: top-down binned SAH and the packed node layout that
:mod:`rtref.geometry.bvh` traverses.

Build: top-down binned SAH (Wald, "On fast construction of SAH-based bounding volume
hierarchies", 2007), one tree level at a time so that every step is a NumPy operation
over all primitives of that level (no Python loop over nodes): per node and axis the
centroids fall into ``BINS`` bins; the split minimises ``C_trav + (A_L N_L + A_R N_R) / A``
against the leaf's cost ``N``. A node whose centroids coincide is split at its median.
Nodes of at least ``2 SAH_SAMPLE`` primitives fill their bins from an even sample of them
(the top levels, which hold every primitive, cost a fraction).

Layout: the nodes in depth-first order, eight 32-bit words each, gathered as two float4
packets: ``(lo.xyz, miss)`` and ``(hi.xyz, first * 16 + count)``. ``count`` 0 is an
inner node, whose first child is the next node. ``miss`` is the node after its subtree.
Bounds are float32, rounded outwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BINS", "COUNT_BITS", "END", "LEAF_MAX", "SAH_MIN", "SAH_SAMPLE", "HostBVH",
           "build_host"]

BINS = 16
SAH_MIN = 64  # nodes of more primitives are split by the SAH, smaller ones at the middle
SAH_SAMPLE = 4096  # nodes of at least twice this many bin a sample of about this many
LEAF_MAX = 4  # primitives per leaf
END = 0xFFFFFFFF  # the miss link past the last node
COUNT_BITS = 4  # a node word: first * 2^COUNT_BITS + count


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
        return self.nodes[:, 7] >> COUNT_BITS

    @property
    def count(self) -> np.ndarray:
        return self.nodes[:, 7] & ((1 << COUNT_BITS) - 1)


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
    if n >= 1 << (32 - COUNT_BITS):
        raise ValueError(f"BVH of {n} primitives: at most {(1 << (32 - COUNT_BITS)) - 1}")
    # float32 columns for the binning (half the memory traffic of float64; the SAH only
    # ranks splits, the stored bounds come from the float64 ones).
    box = [np.ascontiguousarray(a[:, c], np.float32) for a in (lo, hi) for c in range(3)]
    cent = [0.5 * (box[c] + box[c + 3]) for c in range(3)]
    # The primitives of the nodes still to split, kept grouped by node between levels
    # (each node a contiguous run) so that every per-node quantity is a segment
    # reduction over contiguous memory instead of a gather from the input. A level's
    # nodes run SAH nodes first, then middle-split ones, then leaves: the binning sees a
    # prefix of the arrays (``box`` holds only that prefix) and leaves drop off the end.
    prim = np.arange(n, dtype=np.int32)
    order = np.empty(n, np.int32)
    # Per node, by id: children (-1: leaf), first, and its range's length.
    left, right, first, size = [], [], [], []
    levels: list[np.ndarray] = []
    act_start, act_count = np.array([0]), np.array([n])
    next_id = 0
    while len(act_start):
        A = len(act_start)
        ids = np.arange(next_id, next_id + A)
        next_id += A
        levels.append(ids)
        first.append(act_start)
        size.append(act_count)
        seg_begin = np.cumsum(act_count) - act_count
        # A node that fits is always a leaf (the SAH is not asked whether to split it).
        n_inner = int(np.count_nonzero(act_count > leaf_max))
        m = int(act_count[:n_inner].sum())
        if n_inner < A:  # ---- Leaves: their primitives are final ----
            lc = act_count[n_inner:]
            offset = np.repeat(act_start[n_inner:] - seg_begin[n_inner:], lc)
            order[offset + np.arange(m, m + int(lc.sum()))] = prim[m:]
        lc, rc = np.full(A, -1), np.full(A, -1)
        left.append(lc)
        right.append(rc)
        if n_inner == 0:
            break
        cnt, sb = act_count[:n_inner], seg_begin[:n_inner]
        c = [x[:m] for x in cent]
        # ---- Centroid bounds per node and axis ----
        c_lo = np.stack([np.minimum.reduceat(c[k], sb) for k in range(3)], axis=1)
        c_ext = np.stack([np.maximum.reduceat(c[k], sb) for k in range(3)],
                         axis=1) - c_lo
        best_axis = np.argmax(c_ext, axis=1)
        best_cost = np.where(c_ext.max(axis=1) > 0, 0.0, np.inf)
        n_sah = int(np.count_nonzero(cnt > SAH_MIN))
        m_sah = int(cnt[:n_sah].sum())
        go_left = np.empty(m, bool)
        # Small nodes split at the middle of their longest centroid axis; binning them
        # costs more than the quality it buys.
        if n_sah < n_inner:
            k = slice(n_sah, n_inner)
            mid = c_lo[k][np.arange(n_inner - n_sah), best_axis[k]] + 0.5 * c_ext[k][
                np.arange(n_inner - n_sah), best_axis[k]]
            ax = np.repeat(best_axis[k], cnt[k])
            v = c[0][m_sah:].copy()
            for a in (1, 2):
                np.copyto(v, c[a][m_sah:], where=ax == a)
            go_left[m_sah:] = v < np.repeat(mid, cnt[k])
        if n_sah:
            cost, bin_p, split = _sah([x[:m_sah] for x in c], box, cnt[:n_sah],
                                      c_lo[:n_sah], c_ext[:n_sah], max_bins)
            best_cost[:n_sah] = cost
            np.less_equal(bin_p, split, out=go_left[:m_sah])
        # ---- Leaf or split: every node here splits ----
        median = ~np.isfinite(best_cost)  # centroids coincide
        if median.any():
            go_left = _median_split(go_left, median, sb, cnt)
        # A plane that rounding put outside the centroids' range leaves a side empty:
        # those nodes too are split at the median, so that every level makes progress.
        n_left = np.add.reduceat(go_left, sb, dtype=np.int64)
        empty = (n_left == 0) | (n_left == cnt)
        if empty.any():
            go_left = _median_split(go_left, empty, sb, cnt)
            n_left = np.add.reduceat(go_left, sb, dtype=np.int64)
        # ---- Children: the next level, SAH nodes first and leaves last ----
        ch_start = np.stack([act_start[:n_inner], act_start[:n_inner] + n_left],
                            axis=1).ravel()
        ch_count = np.stack([n_left, cnt - n_left], axis=1).ravel()
        kind = np.where(ch_count > SAH_MIN, 0, np.where(ch_count > leaf_max, 1, 2))
        perm = np.argsort(kind, kind="stable")
        slot = np.empty_like(perm)
        slot[perm] = np.arange(len(perm))
        lc[:n_inner], rc[:n_inner] = next_id + slot[0::2], next_id + slot[1::2]
        act_start, act_count = ch_start[perm], ch_count[perm]
        # ---- Partition, stably, into the children's runs in the next level's order ----
        # A primitive at i with ``before`` left-goers ahead of it in the level goes to
        # its left run's start plus the left-goers ahead of it in its node, or to its
        # right run's start plus the right-goers ahead of it (i - before, less the
        # node's start): per node a constant, plus before or i - before.
        run = (np.cumsum(act_count) - act_count)[slot]  # per child, its run's start
        before = np.cumsum(go_left, dtype=np.int64)
        before -= go_left
        b0 = before[sb]
        i_minus = np.arange(m) - before
        dest = np.where(go_left, before + np.repeat(run[0::2] - b0, cnt),
                        i_minus + np.repeat(run[1::2] - sb + b0, cnt))
        src = np.empty(m, np.int64)
        src[dest] = np.arange(m)
        m_next = int(act_count[kind[perm] < 2].sum())
        m_next_sah = int(act_count[kind[perm] == 0].sum())
        src_inner = src[:m_next]
        prim = prim[:m][src]
        cent = [x[src_inner] for x in c]
        box = [x[src[:m_next_sah]] for x in box]
    first_all, size_all = np.concatenate(first), np.concatenate(size)
    left_all, right_all = np.concatenate(left), np.concatenate(right)
    # ---- Node bounds (float64): leaves from their primitives, inner ones bottom up ----
    leaves = np.nonzero(left_all < 0)[0]
    leaves = leaves[np.argsort(first_all[leaves])]
    pl, ph = lo[order], hi[order]
    n_lo, n_hi = np.empty((len(first_all), 3)), np.empty((len(first_all), 3))
    n_lo[leaves] = np.minimum.reduceat(pl, first_all[leaves], axis=0)
    n_hi[leaves] = np.maximum.reduceat(ph, first_all[leaves], axis=0)
    for ids in reversed(levels):
        inner = ids[left_all[ids] >= 0]
        a, b = left_all[inner], right_all[inner]
        n_lo[inner] = np.minimum(n_lo[a], n_lo[b])
        n_hi[inner] = np.maximum(n_hi[a], n_hi[b])
    count = np.where(left_all < 0, size_all, 0)
    return _layout(n_lo, n_hi, left_all, right_all, first_all, count, levels, order)


def _median_split(go_left, nodes, sb, cnt):
    """``go_left`` with the nodes in ``nodes`` split at their median position."""
    rank = np.arange(len(go_left)) - np.repeat(sb, cnt)
    return np.where(np.repeat(nodes, cnt), rank < np.repeat(cnt // 2, cnt), go_left)


def _sah(c, box, count, c_lo, c_ext, max_bins):
    """Binned SAH for nodes whose primitives are contiguous runs (``count`` each) of
    ``c`` and ``box``: per node the cost of its best split (inf: none, the centroids
    coincide), and per primitive its bin on that node's best axis and the split bin (it
    goes left if its bin is at most the split)."""
    A = len(count)
    bins = max_bins
    per_node = count
    base = np.repeat(np.arange(A) * bins, count)
    # A big node's bins are filled from an even sample of its primitives (every
    # ``stride``-th of its run): the plane is chosen among the same candidates from
    # nearly the same counts and bounds, at a fraction of the cost of the top levels.
    stride = np.maximum(count // SAH_SAMPLE, 1)
    keep = slice(None)
    if stride.max() > 1:
        rank = np.arange(len(base)) - np.repeat(np.cumsum(count) - count, count)
        keep = np.flatnonzero(rank % np.repeat(stride, count) == 0)
        box = [x[keep] for x in box]
        count = (count + stride - 1) // stride
    cost_best = np.full(A, np.inf)
    axis_best = np.zeros(A, np.int64)
    split_best = np.zeros(A, np.int64)
    b_axes = []
    for axis in range(3):
        lo, ext = c_lo[:, axis], c_ext[:, axis]
        scale = np.where(ext > 0, bins / np.where(ext > 0, ext, 1), 0).astype(np.float32)
        t = c[axis] - np.repeat(lo, per_node)
        t *= np.repeat(scale, per_node)
        b = t.astype(np.intp)
        np.minimum(b, bins - 1, out=b)
        b_axes.append(b)
        key = (b + base)[keep]
        cnt = np.bincount(key, minlength=A * bins).reshape(A, bins)
        blo = np.empty((A, bins, 3), np.float32)
        bhi = np.empty((A, bins, 3), np.float32)
        for d in range(3):
            x = np.full(A * bins, np.inf, np.float32)
            np.minimum.at(x, key, box[d])
            blo[:, :, d] = x.reshape(A, bins)
            x = np.full(A * bins, -np.inf, np.float32)
            np.maximum.at(x, key, box[d + 3])
            bhi[:, :, d] = x.reshape(A, bins)
        # Left of split j: bins 0..j; right: j+1..bins-1.
        l_lo = np.minimum.accumulate(blo, axis=1)[:, :-1]
        l_hi = np.maximum.accumulate(bhi, axis=1)[:, :-1]
        r_lo = np.minimum.accumulate(blo[:, ::-1], axis=1)[:, ::-1][:, 1:]
        r_hi = np.maximum.accumulate(bhi[:, ::-1], axis=1)[:, ::-1][:, 1:]
        n_l = np.cumsum(cnt, axis=1)[:, :-1]
        n_r = count[:, None] - n_l
        with np.errstate(invalid="ignore"):
            cost = np.where((n_l > 0) & (n_r > 0),
                            _area(l_lo, l_hi) * n_l + _area(r_lo, r_hi) * n_r, np.inf)
        j = np.argmin(cost, axis=1)
        cj = cost[np.arange(A), j]
        better = cj < cost_best
        cost_best = np.where(better, cj, cost_best)
        axis_best = np.where(better, axis, axis_best)
        split_best = np.where(better, j, split_best)
    ax = np.repeat(axis_best, per_node)
    bin_p = b_axes[0]
    for a in (1, 2):
        np.copyto(bin_p, b_axes[a], where=ax == a)
    return cost_best, bin_p, np.repeat(split_best, per_node)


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
    # Packed by id, then one row gather into depth-first order.
    words = np.empty((m, 8), np.uint32)
    lo32, hi32 = _outward32(lo, hi)
    words[:, 0:3] = lo32.view(np.uint32)
    words[:, 4:7] = hi32.view(np.uint32)
    words[:, 3] = np.where(miss >= m, END, miss)
    words[:, 7] = (first << COUNT_BITS) | count
    by_pre = np.empty(m, np.int64)
    by_pre[pre] = np.arange(m)
    return HostBVH(words[by_pre], order.astype(np.uint32))
