"""Jensen's balanced photon kd-tree (its query is :mod:`rtref.photon.knn`).

Layout
    The tree is *left-balanced* and implicit (Jensen 2001, "Realistic Image Synthesis
    Using Photon Mapping", 6.3-6.4): node ``i`` has children ``2i + 1`` and ``2i + 2``
    and parent ``(i - 1) // 2`` (0-based heap order); every level is full except the
    last, which is filled from the left, so a tree of ``n`` points has
    ``depth = ceil(log2(n + 1))`` levels and holds one point per node. The sizes of
    all subtrees follow from ``n`` alone, which is what makes the tree balanced: a
    node's point is the element of rank ``size(left subtree)`` of its subtree along the
    split axis (a median), everything in the left subtree lies at or below the split
    coordinate and everything in the right subtree at or above it.

Build
    Jensen's ``balance_segment``, one level at a time for all nodes of the level at
    once: each node splits along the axis of largest extent of its *points* (their
    spread, Friedman, Bentley & Finkel 1977), and its points are ordered by one
    vectorised sort of integer keys
    ``(node, rank along the node's axis)`` per level (NumPy). Ranks along each axis
    come from one sort per axis; points with equal coordinates are told apart by their
    index, so duplicates and flat clouds (all photons on a floor) balance exactly.

    Why the points' extent, not the cell's (Jensen's code cuts the points' bounding box
    by the ancestors' planes): in a box of walls, a cell at an edge holds a floor and a
    strip of wall and is tallest along z, so it split at a median z that is the floor's
    own height; a query on the floor lies on that plane and must search both children,
    at every such node below. The points' extent splits such a cell across the floor.
    Measured on the Cornell box's look-up photons (6.5 x 10^4), a nearest query took 52
    loop iterations instead of 77 and tested 53 points instead of 87.

Query
    :mod:`rtref.photon.knn` (k nearest points with a maximum search distance, in one
    Dr.Jit kernel).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The tree is a float32 structure in both precisions (keys pack a float32 distance's bits
# above a 32-bit index; a node record packs x, y, z and a 32-bit code in 16 bytes):
# photon positions rounded to float32 move a neighbour's distance by ~1e-7 relative.
from rtref.core.backend import Array3f32 as Array3f
from rtref.core.backend import Float32 as Float
from rtref.core.backend import UInt32, dr, from_numpy

MAX_POINTS = 1 << 29  # point index and axis share 32 bits; child indices fit an Int32


# ---- Build (NumPy) ----
def _level_sizes(level: int, count: int, n: int, depth: int) -> np.ndarray:
    """Subtree sizes of the first ``count`` nodes of ``level`` in a left-balanced tree of
    ``n`` nodes: the full levels below plus the node's share of the last level."""
    h = depth - 1 - level
    j = np.arange(count, dtype=np.int64)
    first_leaf = ((j + (1 << level)) << h) - 1  # its leftmost descendant on the last level
    return ((1 << h) - 1) + np.clip(n - first_leaf, 0, 1 << h)


def _ranks(P: np.ndarray, bits: int):
    """Per axis: ``order[a][r]``, the point of rank ``r`` along ``a``, and ``rank[a][i]``;
    equal coordinates rank by point index. One integer sort per axis: the float's bits,
    mapped to an unsigned key that orders like the float, above the point index."""
    n = len(P)
    idx = np.arange(n, dtype=np.uint64)
    order = np.empty((3, n), np.int32)
    rank = np.empty((3, n), np.int32)
    for a in range(3):
        u = np.ascontiguousarray(P[:, a]).view(np.uint32)
        key = np.where(u >> 31, ~u, u | np.uint32(0x80000000)).astype(np.uint64)
        order[a] = np.sort((key << np.uint64(bits)) | idx) & np.uint64((1 << bits) - 1)
        rank[a, order[a]] = np.arange(n, dtype=np.int32)
    return order, rank


def balance(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Jensen's balancing of the points ``P`` (n x 3, float32), a level at a time.

    Returns the point index and the split axis of every node (heap order). Each level
    sorts the remaining points by ``(node, rank along the node's axis)``; the point at
    offset ``size(left child)`` of a node's range is its median. The ranks along the
    children's axes then come from one table, ``rank[b][order[a][r]]``. The work arrays
    are allocated once (a fresh array a level costs page faults)."""
    n = len(P)
    depth = n.bit_length()
    bits = max(1, (n - 1).bit_length())
    mask = (1 << bits) - 1
    order, rank = _ranks(P, bits)
    # remap[a, b][r]: rank along b of the point of rank r along a
    remap = np.empty((3, 3, n), np.int32)
    for a in range(3):
        for b in range(3):
            remap[a, b] = np.arange(n, dtype=np.int32) if a == b else rank[b][order[a]]
    remap = remap.ravel()
    node_rank = np.empty(n, np.int64)
    node_axis = np.empty(n, np.int64)

    axis = np.argmax(P.max(0) - P.min(0))[None]  # the root's: its points' extent
    PT = np.ascontiguousarray(P.T)  # coordinates per axis, for the children's extents
    key = np.empty(n, np.int64)  # (node, rank) of each point left
    r = rank[axis[0]].copy()  # rank of each point left along its node's axis
    seg = np.zeros(n, np.int64)  # node (of the current level) of each point left
    keep = np.empty(n, bool)
    kept = np.empty(n, np.int32)
    sizes = np.array([n], np.int64)
    m = n  # points left
    for level in range(depth):
        first, count = (1 << level) - 1, len(sizes)
        k_, r_ = key[:m], r[:m]
        np.left_shift(seg[:m], bits, out=k_)
        k_ |= r_
        if level < depth - 1:
            k_.sort()
        np.bitwise_and(k_, mask, out=r_, casting="unsafe")
        # ---- Medians: rank size(left child) within each node's range ----
        last = level == depth - 1
        left = np.zeros(count, np.int64) if last else _level_sizes(level + 1, 2 * count, n,
                                                                    depth)[0::2]
        med = np.cumsum(sizes) - sizes + left
        node_rank[first:first + count] = r_[med]
        node_axis[first:first + count] = axis
        if last:
            break
        # ---- Children: sizes, points, axes (of their points' extent) ----
        nc = min(2 * count, n - (2 * first + 1))
        csizes = _level_sizes(level + 1, nc, n, depth)
        kp = keep[:m]
        kp[:] = True
        kp[med] = False
        pid = order.ravel()[np.repeat(axis, sizes) * n + r_]  # each point left's index
        m -= count
        np.compress(kp, r_, out=kept[:m])
        seg[:m] = np.repeat(np.arange(nc, dtype=np.int64), csizes)
        pts = np.compress(kp, pid)  # children's points, each child's contiguous
        starts = (np.cumsum(csizes) - csizes)[csizes > 0]
        extent = np.zeros((3, nc), np.float32)
        for a in range(3):
            v = PT[a][pts]
            extent[a, csizes > 0] = (np.maximum.reduceat(v, starts)
                                     - np.minimum.reduceat(v, starts))
        caxis = np.argmax(extent, axis=0)
        code = (axis[np.arange(nc) >> 1] * 3 + caxis) * n  # table of (parent, child) axes
        idx = code[seg[:m]]
        idx += kept[:m]
        np.take(remap, idx, out=r[:m])
        axis, sizes = caxis, csizes
    node_point = order.ravel()[node_axis * n + node_rank]
    return node_point, node_axis


@dataclass(frozen=True)
class KDTree:
    """A left-balanced kd-tree over ``size`` points; per node (heap order, see the
    module's docstring) the index of its point in the array given to ``build``, the
    split axis (0, 1, 2 = x, y, z), the split coordinate and the point's position."""

    size: int  # points (= nodes)
    depth: int  # levels, ceil(log2(size + 1))
    point: UInt32  # node -> index of its point in the built array
    axis: UInt32  # node -> split axis
    split: Float  # node -> split coordinate, position[axis]
    position: Array3f  # node -> the point's position
    node: Float  # packed node records: x, y, z, bits(point << 2 | axis), 16 bytes each

    @staticmethod
    def build(points: Array3f) -> KDTree:
        """Balance ``points`` (Jensen's median splits along the axis of largest extent
        of each cell); every point is stored, duplicates included."""
        dr.eval(points)
        P = np.stack([np.asarray(c.numpy(), np.float32) for c in points], 1)
        return KDTree.from_numpy(P)

    @staticmethod
    def from_numpy(P: np.ndarray) -> KDTree:
        """``build`` from an ``n x 3`` array (converted to float32)."""
        P = np.ascontiguousarray(P, dtype=np.float32).reshape(-1, 3)
        n = len(P)
        if n >= MAX_POINTS:
            raise ValueError(f"KDTree: {n} points; at most {MAX_POINTS - 1} fit the tree")
        if not np.isfinite(P).all():
            raise ValueError("KDTree: every point must be finite (found NaN or infinity)")
        if n == 0:
            z = np.zeros(0, np.float32)
            return KDTree(0, 0, UInt32(), UInt32(), Float(), Array3f(z, z, z), Float())
        node_point, node_axis = balance(P)
        pos = P[node_point]
        code = ((node_point.astype(np.uint32) << 2) | node_axis.astype(np.uint32))
        rec = np.concatenate([pos, code.view(np.float32)[:, None]], 1)
        return KDTree(
            size=n, depth=n.bit_length(),
            point=from_numpy(UInt32, node_point),
            axis=from_numpy(UInt32, node_axis),
            split=from_numpy(Float, pos[np.arange(n), node_axis]),
            position=Array3f(*(from_numpy(Float, pos[:, a]) for a in range(3))),
            # aligned, so that the query reads each record with one packet gather
            node=from_numpy(Float, rec))
