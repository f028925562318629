"""The k-nearest-neighbour query of the photon kd-tree (:mod:`rtref.photon.kdtree`).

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
      (distance bits above point index), to a buffer of ``6k + B`` slots in local
      memory (``B`` = points of a bottom subtree). A *squeeze* keeps the buffer's ``k``
      nearest and shrinks ``tau`` to the ``k``-th distance: before the buffer could
      overflow, every ``SQUEEZE_PERIOD`` iterations for lanes past ``5k`` (all lanes
      of a SIMD packet at once), and once at the end. A squeeze (bisection for the
      k-th key, then compaction) reads the slots in blocks of ``BLOCK``, a symbolic
      loop that stops at the packet's fullest lane: lanes hold a few more than ``k``,
      not ``6k + B``, and the final squeeze was a third of a flat cloud's query time.
      Squeezes during the traversal cost more than the candidates they spare: with
      ``2k + B`` slots (squeezing past ``1.5k``), queries on the caustic scene's floor
      (k = 50 within R = 0.25, where the ball often holds many more) took 2.7 s for
      4 x 10^5; with ``6k + B``, 1.8 s (1.75 s with ``8k``); the benchmark's uniform
      cube and floor ran as fast as before. Unrolled over the slots, the squeeze
      made the kernel grow with ``k`` (the photon mapper's eye pass took 63 s to
      compile at k = 50, 3 s at k = 5); as loops, compilation is the same for every
      ``k``, at the same speed. A
      buffer costs one write per candidate, where a max-heap costs ``log2 k``
      dependent reads and writes at lane-dependent slots per candidate.

    Speed: queries in a spatially coherent order (pixels, or a Morton sort) run about
    1.5x faster than random ones; a ``max_radius`` near the expected k-th distance is
    fastest (an unbounded search is about 3x slower, as ``tau`` starts loose); pruning
    uses only the distance to the splitting plane (Jensen's), so a query far outside
    the cloud with no radius visits most nodes. ``k`` (the buffer's size), not the
    tree's size or the radius, selects the kernel; its code does not grow with ``k``.
    ``knn_found`` leaves the neighbours in the buffer for a symbolic loop over them
    (:class:`Found`; the radiance estimate), ``knn`` copies them into ``k`` slots.

Nearest point
    ``nearest`` is the same traversal for ``k = 1`` with a filter: no buffer, the
    search radius shrinks to each accepted point as it is found (final gathering's
    look-up of precomputed irradiance, :mod:`rtref.photon.irradiance`).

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

# The tree is a float32 structure in both precisions (keys pack a float32 distance's bits
# above a 32-bit index; a node record packs x, y, z and a 32-bit code in 16 bytes):
# photon positions rounded to float32 move a neighbour's distance by ~1e-7 relative.
from rtref.core.backend import Array3f32 as Array3f
from rtref.core.backend import Array4f32 as Array4f
from rtref.core.backend import Bool, Int32, UInt32, UInt64, dr
from rtref.core.backend import Float32 as Float
from rtref.photon.kdtree import KDTree

INVALID = 0xFFFFFFFF  # index of an empty neighbour slot
NO_KEY = 0xFFFFFFFFFFFFFFFF  # larger than every candidate's key
BOTTOM_LEVELS = 3  # levels tested by brute force: subtrees of 7 points
SQUEEZE_PERIOD = 32  # iterations between a packet's joint squeezes (a power of two)
BUFFER_K = 6  # candidate buffer: BUFFER_K * k slots, plus one bottom subtree's
LOCKSTEP_K = 5  # lanes past LOCKSTEP_K * k squeeze together, every SQUEEZE_PERIOD
BLOCK = 8  # buffer slots a squeeze's loops read per iteration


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


@dataclass
class Found:
    """The ``k`` nearest points of each query, as :func:`knn_found` leaves them: keys
    (a squared distance's bits above the point's index, :func:`_key`) in slots
    ``0..count-1`` of the local buffer ``keys``, in no particular order (``keys`` is
    None for an empty tree). ``kth`` is the ``k``-th nearest's key where ``count ==
    k`` (else ``NO_KEY``) and ``r2`` Jensen's squared radius as in ``Neighbours``.
    A symbolic loop over the slots (:meth:`slot`) compiles once for every ``k``."""

    keys: object  # dr.Local of UInt64, or None
    count: UInt32
    r2: Float
    kth: UInt64

    def slot(self, j: UInt32, active: Bool) -> tuple[UInt32, Float, UInt64]:
        """Point index, squared distance and key in slot ``j`` (``j < count``)."""
        key = self.keys.read(j, active)
        return UInt32(key & 0xFFFFFFFF), _key_d2(key), key


# ---- Query: the candidate buffer ----
# A candidate is one 64-bit key: the bit pattern of its squared distance (non-negative
# floats order like their bits) above its point index, so keys order by distance and
# are unique, and one write stores a candidate.
def _key(d2: Float, point: UInt32) -> UInt64:
    return (UInt64(dr.reinterpret_array(UInt32, d2)) << 32) | UInt64(point)


def _key_d2(key: UInt64) -> Float:
    return dr.reinterpret_array(Float, UInt32(key >> 32))


def _blocks(scan, state, count: UInt32, m: Bool, label: str):
    """``scan(j0, *state)`` over the slots ``j0 .. j0 + BLOCK - 1`` for ``j0 = 0, BLOCK,
    ...`` while ``j0 < count`` on lanes ``m``: a symbolic loop, so the kernel is the
    same for every ``k``, each iteration a block of ``BLOCK`` slots unrolled (the loop's
    own cost spread over them; lanes hold a few more than ``k``, and a packet stops at
    its fullest lane's last block)."""
    width = dr.width(count)

    def body(j0, *s):
        return (j0 + BLOCK, *scan(j0, *s))

    out = dr.while_loop((dr.zeros(UInt32, width), *state),  # full width: see docstring
                        lambda j0, *s: m & (j0 < count), body, label=label)
    return tuple(out[1:])


def _split_at(buf, count: UInt32, T: UInt64, m: Bool):
    """Over the buffered keys (slots ``< count``) of lanes ``m``: how many are ``<= T``,
    the largest of those and the smallest of the others."""
    def scan(j0, c, below, above):
        for t in range(BLOCK):
            j = j0 + t
            ok = count > j
            v = buf.read(j, ok)
            le = ok & (v <= T)
            c += dr.select(le, 1, 0)
            below = dr.select(le, dr.maximum(below, v), below)
            above = dr.select(ok & ~le, dr.minimum(above, v), above)
        return c, below, above

    width = dr.width(count)
    return _blocks(scan, (dr.zeros(UInt32, width), dr.zeros(UInt64, width),
                          dr.full(UInt64, NO_KEY, width)), count, m, "rtref.knn_split")


def _keep_nearest(tau: Float, count: UInt32, buf, k: int, m: Bool):
    """On lanes ``m`` (``count >= k``): keep the ``k`` nearest buffered candidates in
    slots ``0..k-1``, set ``tau`` to the ``k``-th squared distance and return its key."""
    # The k-th smallest key T by bisection of [lo, hi], which always holds T; both ends
    # snap to buffered keys, so it takes about log2(count) passes, not 64.
    def search(lo, hi):
        go = m & (lo < hi)
        c, below, above = _split_at(buf, count, lo + ((hi - lo) >> 1), go)
        enough = c >= k
        return dr.select(go & ~enough, above, lo), dr.select(go & enough, below, hi)

    width = dr.width(count)
    # every buffered key is <= hi: d2 <= tau (d2 == tau for keys kept by a squeeze)
    hi = (UInt64(dr.reinterpret_array(UInt32, tau)) << 32) | 0xFFFFFFFF
    _, T = dr.while_loop((dr.zeros(UInt64, width), hi), lambda lo, hi: m & (lo < hi),
                         search, labels=("lo", "hi"), label="rtref.knn_select",
                         max_iterations=64)

    # Compact in place (slot w <= j): the k keys <= T.
    def compact(j0, w, buf):
        for t in range(BLOCK):
            j = j0 + t
            ok = count > j
            v = buf.read(j, ok)
            keep = m & ok & (v <= T)
            buf.write(v, w, keep)
            w = dr.select(keep, w + 1, w)
        return w, buf

    _, buf = _blocks(compact, (dr.zeros(UInt32, width), buf), count, m, "rtref.knn_compact")
    return dr.select(m, _key_d2(T), tau), dr.select(m, UInt32(k), count), buf, T


# ---- Query: the traversal ----
def _traverse(tree: KDTree, q: Array3f, tau: Float, state: tuple, offer, active: Bool,
              label: str, squeeze=None):
    """The stack-free traversal (module docstring) of ``tree`` about the queries ``q``
    with the squared search radius ``tau``, on lanes ``active``.

    ``offer(p, point, m, tau, *state) -> (tau, *state)`` sees every point (position,
    index) of the nodes whose half-spaces intersect the ball of ``tau`` on lanes ``m``
    and may shrink ``tau``; ``squeeze(step, tau, *state, active) -> (tau, *state)``, if
    given, runs after each iteration (``step`` counts them, equal on a packet's live
    lanes). Returns the final ``(tau, *state)``."""
    width = dr.width(q)
    n = tree.size
    bottom = min(BOTTOM_LEVELS, tree.depth)
    first_bottom = (1 << (tree.depth - bottom)) - 1  # first node of the bottom level
    # Opaque sizes: one kernel for every tree (SPPM rebuilds one each pass).
    n_ = dr.opaque(Int32, n)
    first_bottom_ = dr.opaque(Int32, first_bottom)

    def record(idx: UInt32, m: Bool):
        """The node's position, axis and point index (one 16-byte record)."""
        rec = dr.gather(Array4f, tree.node, idx, m)
        code = dr.reinterpret_array(UInt32, rec.w)
        return Array3f(rec.x, rec.y, rec.z), code & 3, code >> 2

    def body(node, prev, step, active, tau, *state):
        at_bottom = active & (node >= first_bottom_)
        inner = active & ~at_bottom
        # ---- Inner node: test its point when coming down ----
        p, axis, point = record(UInt32(node), inner)
        from_parent = prev < node
        tau, *state = offer(p, point, inner & from_parent, tau, *state)

        # ---- Bottom subtree: test all its points ----
        def test_subtree(tau, *state):
            for r in range(bottom):
                base = (UInt32(node) + 1) * (1 << r) - 1
                for o in range(1 << r):
                    idx = base + o
                    m = at_bottom & (Int32(idx) < n_)
                    pb, _, point_b = record(idx, m)
                    tau, *state = offer(pb, point_b, m, tau, *state)
            return (tau, *state)

        tau, *state = dr.if_stmt((tau, *state), at_bottom, test_subtree, lambda *s: s,
                                 label="rtref.knn_bottom")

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
        if squeeze is not None:
            tau, *state = squeeze(step, tau, *state, active)
        return (nxt, Int32(node), step + 1, active & (nxt >= 0), tau, *state)

    node = dr.zeros(Int32, width)  # node visited now (-1: traversal done)
    prev = dr.full(Int32, -1, width)  # node visited before it
    step = dr.zeros(UInt32, width)  # iterations so far: equal on a packet's live lanes
    out = dr.while_loop((node, prev, step, active, tau, *state), lambda *s: s[3], body,
                        label=label, max_iterations=3 * n + 1)
    return tuple(out[4:])


# ---- Query ----
def knn_found(tree: KDTree, query: Array3f, k: int,
              max_radius: Float | float = float("inf"), active: Bool | bool = True) -> Found:
    """The ``k`` points of ``tree`` nearest to each query with ``d^2 < max_radius^2``.

    Exact (ties broken arbitrarily), vectorised over the queries, one Dr.Jit kernel;
    ``k`` is structural (one kernel per value). See the module's docstring for the
    algorithm and :class:`Found` for the result's layout.
    """
    if not isinstance(k, int) or k < 1:
        raise ValueError(f"knn: k must be a positive int, not {k!r}")
    width = max(dr.width(query), dr.width(max_radius), dr.width(active))
    q, r2_max, active = _prepare(query, max_radius, active, width)
    if tree.size == 0:
        return Found(None, dr.zeros(UInt32, width), r2_max, dr.full(UInt64, NO_KEY, width))
    B = (1 << min(BOTTOM_LEVELS, tree.depth)) - 1  # points of a bottom subtree
    cap = BUFFER_K * k + B  # buffer slots: room for one more iteration after a squeeze

    def offer(p: Array3f, point: UInt32, m: Bool, tau: Float, count: UInt32, buf):
        d2 = dr.squared_norm(p - q)
        take = m & (d2 < tau)
        buf.write(_key(d2, point), count, take)
        return tau, dr.select(take, count + 1, count), buf

    # ---- Keep the k nearest before the buffer could overflow ----
    # A squeeze costs the same for one lane as for all lanes of a SIMD packet, so lanes
    # well past k also squeeze together every SQUEEZE_PERIOD iterations (the step count
    # is the same on all live lanes of a packet); large search radii would otherwise
    # squeeze each lane at its own time.
    def squeeze(step, tau, count, buf, active):
        lockstep = (step & (SQUEEZE_PERIOD - 1)) == 0
        now = active & ((count > cap - B) | (lockstep & (count > LOCKSTEP_K * k)))
        return dr.if_stmt(
            (tau, count, buf), now, lambda *s: _keep_nearest(*s, k, now)[:3],
            lambda *s: s, arg_labels=("tau", "count", "buf"), label="rtref.knn_keep")

    # ---- Loop state ----
    tau = Float(r2_max)  # squared search radius: max_radius^2, then the k-th distance
    count = dr.zeros(UInt32, width)  # buffered candidates (full width: see docstring)
    buf = dr.alloc_local(UInt64, cap)  # candidates' keys
    tau, count, buf = _traverse(tree, q, tau, (count, buf), offer, active, "rtref.knn",
                                squeeze)
    # ---- ... and at the end, once for all the lanes of a packet; where exactly k
    # were found too, for the k-th key (their largest) ----
    last = count >= k
    tau, count, buf, kth = dr.if_stmt(
        (tau, count, buf, dr.full(UInt64, NO_KEY, width)), last,
        lambda *s: _keep_nearest(*s[:3], k, last), lambda *s: s,
        arg_labels=("tau", "count", "buf", "kth"), label="rtref.knn_keep")
    return Found(buf, count, dr.select(count >= k, _key_d2(kth), r2_max), kth)


def _prepare(query, max_radius, active, width: int):
    """The queries in float32, ``max_radius^2`` (opaque: one kernel for every radius)
    and the mask, all at the queries' width."""
    if isinstance(max_radius, (int, float)):
        max_radius = dr.opaque(Float, max_radius)
    query, max_radius = Array3f(query), Float(max_radius)  # float32 (see the imports)
    r2_max = dr.zeros(Float, width) + dr.square(max_radius)
    return query, r2_max, dr.full(Bool, True, width) & active


def nearest(tree: KDTree, query: Array3f, max_radius: Float | float = float("inf"),
            accept=None, active: Bool | bool = True) -> tuple[UInt32, Float]:
    """The point of ``tree`` nearest to each query with ``d^2 < max_radius^2`` among
    those that ``accept(point, mask) -> Bool`` keeps (all if None): its index into the
    array given to ``KDTree.build`` (``INVALID`` if none) and squared distance (``inf``).

    Exact, one Dr.Jit kernel; the search radius shrinks at each point found, so no
    buffer is needed (``knn_found`` with ``k = 1`` would squeeze at every candidate).
    Points that ``accept`` rejects do not shrink it."""
    width = max(dr.width(query), dr.width(max_radius), dr.width(active))
    q, r2_max, active = _prepare(query, max_radius, active, width)
    best = dr.full(UInt32, INVALID, width)
    if tree.size == 0:
        return best, dr.full(Float, dr.inf, width)

    def offer(p: Array3f, point: UInt32, m: Bool, tau: Float, best: UInt32):
        d2 = dr.squared_norm(p - q)
        take = m & (d2 < tau)
        if accept is not None:
            take &= accept(point, take)
        return dr.select(take, d2, tau), dr.select(take, point, best)

    tau, best = _traverse(tree, q, Float(r2_max), (best,), offer, active, "rtref.nearest")
    return best, dr.select(best != INVALID, tau, dr.inf)


def knn(tree: KDTree, query: Array3f, k: int, max_radius: Float | float = float("inf"),
        active: Bool | bool = True) -> Neighbours:
    """The ``k`` points of ``tree`` nearest to each query with ``d^2 < max_radius^2``
    (:func:`knn_found`), as ``k`` slots (``Neighbours``: one variable per slot, for
    callers that read them all; :class:`Found` loops over them symbolically)."""
    found = knn_found(tree, query, k, max_radius, active)
    index, d2 = [], []
    for j in range(k):
        ok = found.count > j
        key = found.keys[j] if found.keys is not None else UInt64(0)
        index.append(dr.select(ok, UInt32(key & 0xFFFFFFFF), INVALID))
        d2.append(dr.select(ok, _key_d2(key), dr.inf))
    return Neighbours(index, d2, found.count, found.r2)
