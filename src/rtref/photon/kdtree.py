"""Jensen's balanced photon kd-tree and its k-nearest-neighbour query.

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
    once: each node splits along the axis of largest extent of its *cell* (the
    points' bounding box cut by the splitting planes of its ancestors, as Jensen's code
    does), and its points are ordered by one vectorised sort of integer keys
    ``(node, rank along the node's axis)`` per level (NumPy). Ranks along each axis
    come from one sort per axis; points with equal coordinates are told apart by their
    index, so duplicates and flat clouds (all photons on a floor) balance exactly.

Query
    ``knn`` finds, for each query, the ``k`` points nearest to it among those with
    ``d^2 < max_radius^2`` (exact; ties are broken arbitrarily), inside one Dr.Jit
    kernel (a symbolic loop, one query per lane):

    * the traversal is stack-free (Wald 2022, "A Stack-Free Traversal Algorithm for
      Left-Balanced k-d Trees", JCGT 11(4)): from the node visited and the one visited
      before it, index arithmetic tells whether the traversal came down from the parent
      (visit the near child), up from the near child (visit the far child if its
      half-space is nearer than the search radius) or up from the far child (go up);
    * the last ``BOTTOM_LEVELS`` levels are not traversed: a node at that height is
      the root of a small subtree whose points are all tested in one loop iteration,
      which halves the iterations (and the lanes' divergence);
    * candidates nearer than the search radius ``tau`` are appended, as one 64-bit key
      (distance bits above point index), to a buffer of ``2k + B`` slots in local
      memory (``B`` = points of a bottom subtree). A *squeeze* keeps the buffer's ``k``
      nearest and shrinks ``tau`` to the ``k``-th distance: before the buffer could
      overflow, every ``SQUEEZE_PERIOD`` iterations for lanes well past ``k`` (all
      lanes of a SIMD packet at once), and once at the end. A squeeze (bisection for
      the k-th key, then compaction) reads the slots past ``k`` in blocks of ``BLOCK``
      and skips a block that no lane of the packet fills: lanes hold a few more than
      ``k``, not ``2k + B``, and the final squeeze was a third of a flat cloud's query
      time (skipping: 5-19% more queries per second). A buffer costs one write
      per candidate, where a max-heap costs ``log2 k`` dependent reads and writes at
      lane-dependent slots per candidate.

    Speed: queries in a spatially coherent order (pixels, or a Morton sort) run about
    1.5x faster than random ones; a ``max_radius`` near the expected k-th distance is
    fastest (an unbounded search is about 3x slower, as ``tau`` starts loose); pruning
    uses only the distance to the splitting plane (Jensen's), so a query far outside
    the cloud with no radius visits most nodes. ``k``, not the tree's size or the
    radius, selects the kernel.

Dr.Jit 1.5 caveat (local memory)
    In a symbolic loop, a local-memory index whose *initial value has width 1* (for
    example ``UInt32(0)``) is compiled as uniform across the lanes even after the body
    makes it lane-dependent: the LLVM backend reads or writes one slot, the one of the
    highest active lane, with a vector load/store instead of a gather/scatter, so
    lanes writing different slots lose their writes (very likely what the Whitted
    integrator ran into: its stack pointer started as ``UInt32(0)``). Here every loop
    variable that indexes local memory starts at the full width of the query
    (``dr.zeros(UInt32, width)``); then Dr.Jit checks at run time whether the index is
    uniform and scatters otherwise.
    ``tests/test_kdtree.py`` runs the query in symbolic and evaluated loops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The tree is a float32 structure in both precisions (keys pack a float32 distance's bits
# above a 32-bit index; a node record packs x, y, z and a 32-bit code in 16 bytes):
# photon positions rounded to float32 move a neighbour's distance by ~1e-7 relative.
from rtref.backend import Array3f32 as Array3f
from rtref.backend import Array4f32 as Array4f
from rtref.backend import Bool, Int32, UInt32, UInt64, dr
from rtref.backend import Float32 as Float

INVALID = 0xFFFFFFFF  # index of an empty neighbour slot
BOTTOM_LEVELS = 3  # levels tested by brute force: subtrees of 7 points
SQUEEZE_PERIOD = 32  # iterations between a packet's joint squeezes (a power of two)
BLOCK = 8  # buffer slots past k that a squeeze scans or skips together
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
    coord = np.stack([P[order[a], a] for a in range(3)])  # sorted, per axis
    # remap[a, b][r]: rank along b of the point of rank r along a
    remap = np.empty((3, 3, n), np.int32)
    for a in range(3):
        for b in range(3):
            remap[a, b] = np.arange(n, dtype=np.int32) if a == b else rank[b][order[a]]
    remap = remap.ravel()
    node_rank = np.empty(n, np.int64)
    node_axis = np.empty(n, np.int64)

    lo, hi = coord[:, :1].T.copy(), coord[:, -1:].T.copy()  # cell of each node
    axis = np.argmax(hi - lo, axis=1)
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
        split = coord.ravel()[axis * n + r_[med]]
        # ---- Children: cells cut at the split, axes, sizes, points ----
        nc = min(2 * count, n - (2 * first + 1))
        clo, chi = np.repeat(lo, 2, axis=0)[:nc], np.repeat(hi, 2, axis=0)[:nc]
        L, R = np.arange(0, nc, 2), np.arange(1, nc, 2)
        chi.reshape(-1)[L * 3 + axis[L >> 1]] = split[L >> 1]
        clo.reshape(-1)[R * 3 + axis[R >> 1]] = split[R >> 1]
        caxis = np.argmax(chi - clo, axis=1)
        csizes = _level_sizes(level + 1, nc, n, depth)
        kp = keep[:m]
        kp[:] = True
        kp[med] = False
        m -= count
        np.compress(kp, r_, out=kept[:m])
        seg[:m] = np.repeat(np.arange(nc, dtype=np.int64), csizes)
        code = (axis[np.arange(nc) >> 1] * 3 + caxis) * n  # table of (parent, child) axes
        idx = code[seg[:m]]
        idx += kept[:m]
        np.take(remap, idx, out=r[:m])
        lo, hi, axis, sizes = clo, chi, caxis, csizes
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
            point=UInt32(node_point.astype(np.uint32)),
            axis=UInt32(node_axis.astype(np.uint32)),
            split=Float(pos[np.arange(n), node_axis]),
            position=Array3f(*(pos[:, a].copy() for a in range(3))),
            # a Dr.Jit-made copy, which packet (16-byte) gathers need; Dr.Jit 1.5 uses
            # them only unmasked outside symbolic loops, so the query's record
            # reads are four 4-byte gathers (checked in the LLVM IR)
            node=dr.copy(Float(rec.ravel())))


@dataclass
class Neighbours:
    """The ``k`` nearest points of each query (``knn``'s result).

    Slot ``j < count`` of ``index``/``d2`` holds a neighbour, in no particular order;
    the others hold ``INVALID`` and ``inf``, so gathers must be masked with
    ``valid(j)``. ``r2`` is Jensen's squared radius of the disc that the photons cover:
    the ``k``-th squared distance when ``k`` were found, else ``max_radius^2``.
    Use the slots in one kernel, or ``dr.eval(nb)`` them together: evaluating them one
    by one would run the query once per slot.
    """

    index: list[UInt32]  # k slots: point index into the array given to KDTree.build
    d2: list[Float]  # k slots: squared distance to the query
    count: UInt32  # neighbours found, <= k
    r2: Float  # squared radius for the density estimate (see above)

    def valid(self, j: int) -> Bool:
        return self.count > j

    @property
    def d2_max(self) -> Float:
        """Largest squared distance among those found (0 where none was found)."""
        m = Float(0.0)
        for j, d2 in enumerate(self.d2):
            m = dr.select(self.valid(j), dr.maximum(m, d2), m)
        return m


# ---- Query: the candidate buffer ----
# A candidate is one 64-bit key: the bit pattern of its squared distance (non-negative
# floats order like their bits) above its point index, so keys order by distance and
# are unique, and one write stores a candidate.
def _key(d2: Float, point: UInt32) -> UInt64:
    return (UInt64(dr.reinterpret_array(UInt32, d2)) << 32) | UInt64(point)


def _key_d2(key: UInt64) -> Float:
    return dr.reinterpret_array(Float, UInt32(key >> 32))


def _split_at(buf, count: UInt32, T: UInt64, k: int, cap: int):
    """Over the buffered keys (slots ``< count``): how many are ``<= T``, the largest
    of those and the smallest of the others."""
    def scan(j0, j1, c, below, above):
        for j in range(j0, j1):
            v = buf[j]
            ok = count > j
            le = ok & (v <= T)
            c += dr.select(le, 1, 0)
            below = dr.select(le, dr.maximum(below, v), below)
            above = dr.select(ok & ~le, dr.minimum(above, v), above)
        return c, below, above

    state = scan(0, k, UInt32(0), UInt64(0), UInt64(0xFFFFFFFFFFFFFFFF))
    return _past_k(scan, state, count, k, cap)


def _past_k(scan, state, count, k, cap):
    """``scan`` the slots from ``k`` on in blocks of ``BLOCK``, each only where a lane
    of the packet has keys there (most lanes hold a few more than ``k``)."""
    for j0 in range(k, cap, BLOCK):
        j1 = min(j0 + BLOCK, cap)
        state = dr.if_stmt(state, count > j0, lambda *s, j0=j0, j1=j1: scan(j0, j1, *s),
                           lambda *s: s, label="rtref.knn_block")
    return state


def _keep_nearest(tau: Float, count: UInt32, buf, k: int, cap: int, m: Bool):
    """On lanes ``m`` (``count > k``): keep the ``k`` nearest buffered candidates in
    slots ``0..k-1`` and set ``tau`` to the ``k``-th squared distance."""
    # The k-th smallest key T by bisection of [lo, hi], which always holds T; both ends
    # snap to buffered keys, so it takes about log2(count) passes, not 64.
    def search(lo, hi):
        c, below, above = _split_at(buf, count, lo + ((hi - lo) >> 1), k, cap)
        go = m & (lo < hi)
        enough = c >= k
        return dr.select(go & ~enough, above, lo), dr.select(go & enough, below, hi)

    width = dr.width(count)
    # every buffered key is <= hi: d2 <= tau (d2 == tau for keys kept by a squeeze)
    hi = (UInt64(dr.reinterpret_array(UInt32, tau)) << 32) | 0xFFFFFFFF
    _, T = dr.while_loop((dr.zeros(UInt64, width), hi), lambda lo, hi: m & (lo < hi),
                         search, labels=("lo", "hi"), label="rtref.knn_select",
                         max_iterations=64)
    # Compact in place (slot w <= j): the k keys <= T.
    def compact(j0, j1, w, buf):
        for j in range(j0, j1):
            v = buf[j]
            keep = m & (count > j) & (v <= T)
            buf.write(v, w, keep)
            w = dr.select(keep, w + 1, w)
        return w, buf

    # slots below k hold keys of every squeezing lane (count > k) ...
    w, buf = compact(0, k, dr.zeros(UInt32, width), buf)  # full width: see docstring
    w, buf = _past_k(compact, (w, buf), count, k, cap)
    return dr.select(m, _key_d2(T), tau), dr.select(m, UInt32(k), count), buf


# ---- Query ----
def knn(tree: KDTree, query: Array3f, k: int, max_radius: Float | float = float("inf"),
        active: Bool | bool = True) -> Neighbours:
    """The ``k`` points of ``tree`` nearest to each query with ``d^2 < max_radius^2``.

    Exact (ties broken arbitrarily), vectorised over the queries, one Dr.Jit kernel;
    ``k`` is structural (one kernel per value). See the module's docstring for the
    algorithm and ``Neighbours`` for the result's layout.
    """
    if not isinstance(k, int) or k < 1:
        raise ValueError(f"knn: k must be a positive int, not {k!r}")
    width = max(dr.width(query), dr.width(max_radius), dr.width(active))
    if isinstance(max_radius, (int, float)):  # opaque: one kernel for every radius
        max_radius = dr.opaque(Float, max_radius)
    query, max_radius = Array3f(query), Float(max_radius)  # float32 (see the imports)
    r2_max = dr.zeros(Float, width) + dr.square(max_radius)
    active = dr.full(Bool, True, width) & active
    n = tree.size
    if n == 0:
        return Neighbours([dr.full(UInt32, INVALID, width)] * k, [dr.full(Float, dr.inf,
                          width)] * k, dr.zeros(UInt32, width), r2_max)
    q = query
    bottom = min(BOTTOM_LEVELS, tree.depth)
    first_bottom = (1 << (tree.depth - bottom)) - 1  # first node of the bottom level
    B = (1 << bottom) - 1  # points of a bottom subtree
    cap = 2 * k + B  # buffer slots: room for one more iteration after a squeeze
    # Opaque sizes: one kernel for every tree (SPPM rebuilds one each pass).
    n_ = dr.opaque(Int32, n)
    first_bottom_ = dr.opaque(Int32, first_bottom)

    def record(idx: UInt32, m: Bool):
        """The node's position, axis and point index (one 16-byte record)."""
        rec = dr.gather(Array4f, tree.node, idx, m)
        code = dr.reinterpret_array(UInt32, rec.w)
        return Array3f(rec.x, rec.y, rec.z), code & 3, code >> 2

    def offer(p: Array3f, point: UInt32, m: Bool, tau: Float, count: UInt32, buf):
        d2 = dr.squared_norm(p - q)
        take = m & (d2 < tau)
        buf.write(_key(d2, point), count, take)
        return dr.select(take, count + 1, count)

    # ---- Loop state ----
    node = dr.zeros(Int32, width)  # node visited now (-1: traversal done)
    prev = dr.full(Int32, -1, width)  # node visited before it
    tau = Float(r2_max)  # squared search radius: max_radius^2, then the k-th distance
    count = dr.zeros(UInt32, width)  # buffered candidates (full width: see docstring)
    buf = dr.alloc_local(UInt64, cap)  # candidates' keys
    step = dr.zeros(UInt32, width)  # iterations so far: equal on a packet's live lanes

    def body(node, prev, tau, count, buf, step, active):
        at_bottom = active & (node >= first_bottom_)
        inner = active & ~at_bottom
        # ---- Inner node: test its point when coming down ----
        p, axis, point = record(UInt32(node), inner)
        from_parent = prev < node
        count = offer(p, point, inner & from_parent, tau, count, buf)

        # ---- Bottom subtree: test all its points ----
        def test_subtree(count, buf):
            for r in range(bottom):
                base = (UInt32(node) + 1) * (1 << r) - 1
                for o in range(1 << r):
                    idx = base + o
                    m = at_bottom & (Int32(idx) < n_)
                    pb, _, point_b = record(idx, m)
                    count = offer(pb, point_b, m, tau, count, buf)
            return count, buf

        count, buf = dr.if_stmt((count, buf), at_bottom, test_subtree, lambda *s: s,
                                arg_labels=("count", "buf"), label="rtref.knn_bottom")

        # ---- Next node (stack-free: from where we came) ----
        diff = dr.select(axis == 0, q.x - p.x, dr.select(axis == 1, q.y - p.y, q.z - p.z))
        right = dr.select(diff > 0, 1, 0)  # the query's side of the splitting plane
        near = 2 * node + 1 + right
        far = near + 1 - 2 * right
        far_ok = (far < n_) & (dr.square(diff) < tau)
        up = (node + 1) // 2 - 1
        down = dr.select(near < n_, near, dr.select(far_ok, far, up))
        back = dr.select((prev == near) & far_ok, far, up)
        nxt = dr.select(at_bottom, up, dr.select(from_parent, down, back))

        # ---- Keep the k nearest before the buffer could overflow ----
        # A squeeze costs the same for one lane as for all lanes of a SIMD packet, so
        # lanes well past k also squeeze together every SQUEEZE_PERIOD iterations (the
        # step count is the same on all live lanes of a packet); large search radii
        # would otherwise squeeze each lane at its own time.
        lockstep = (step & (SQUEEZE_PERIOD - 1)) == 0
        squeeze = active & ((count > cap - B) | (lockstep & (count > k + k // 2)))
        tau, count, buf = dr.if_stmt(
            (tau, count, buf), squeeze, lambda *s: _keep_nearest(*s, k, cap, squeeze),
            lambda *s: s, arg_labels=("tau", "count", "buf"), label="rtref.knn_keep")
        return nxt, Int32(node), tau, count, buf, step + 1, active & (nxt >= 0)

    state = dr.while_loop(
        (node, prev, tau, count, buf, step, active), lambda *s: s[-1], body,
        labels=("node", "prev", "tau", "count", "buf", "step", "active"),
        label="rtref.knn", max_iterations=3 * n + 1)
    _, _, tau, count, buf, _, _ = state
    # ---- ... and at the end, once for all the lanes of a packet ----
    squeeze = count > k
    tau, count, buf = dr.if_stmt(
        (tau, count, buf), squeeze, lambda *s: _keep_nearest(*s, k, cap, squeeze),
        lambda *s: s, arg_labels=("tau", "count", "buf"), label="rtref.knn_keep")

    # ---- Result: slots 0..count-1 ----
    index, d2 = [], []
    for j in range(k):
        ok = count > j
        key = buf[j]
        index.append(dr.select(ok, UInt32(key & 0xFFFFFFFF), INVALID))
        d2.append(dr.select(ok, _key_d2(key), dr.inf))
    nb = Neighbours(index, d2, count, r2_max)
    nb.r2 = dr.select(count >= k, nb.d2_max, r2_max)
    return nb
