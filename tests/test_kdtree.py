"""The photon kd-tree: balanced by median splits, and k-nearest queries equal to brute
force (SciPy's cKDTree) on uniform, clustered, duplicated, flat and linear point sets,
in symbolic and in evaluated loops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rtref.core.backend import Array3f, Bool, Float, UInt32, dr
from rtref.photon.kdtree import KDTree
from rtref.photon.knn import INVALID, knn, nearest


# ---- Point sets ----
def cloud(kind: str, n: int, rng) -> np.ndarray:
    if kind == "uniform":
        P = rng.random((n, 3))
    elif kind == "clustered":  # a few tight blobs and a sparse background
        centres = rng.random((8, 3))
        P = centres[rng.integers(0, 8, n)] + rng.normal(0, 0.01, (n, 3))
        P[: n // 10] = rng.random((n // 10, 3))
    elif kind == "duplicates":  # every point shared by about 30 photons
        P = rng.random((max(n // 30, 1), 3))[rng.integers(0, max(n // 30, 1), n)]
    elif kind == "plane":  # all photons on a floor
        P = rng.random((n, 3))
        P[:, 2] = 0.25
    elif kind == "line":
        P = np.zeros((n, 3))
        P[:, 0] = rng.random(n)
        P[:, 1:] = 0.5
    else:
        raise ValueError(kind)
    return P.astype(np.float32)


def queries(P: np.ndarray, m: int, rng) -> np.ndarray:
    """Near the points, and a tenth of them far outside the cloud."""
    Q = P[rng.integers(0, len(P), m)] + rng.normal(0, 0.02, (m, 3))
    far = rng.random(m) < 0.1
    Q[far] = rng.normal(0, 1, (far.sum(), 3)) * 5 + 0.5
    return Q.astype(np.float32)


def device(X: np.ndarray) -> Array3f:
    return Array3f(*(Float(np.ascontiguousarray(X[:, a])) for a in range(3)))


# ---- Brute force comparison ----
def check_knn(P, Q, k, radius, nb):
    """``nb`` holds, per query, k nearest points within ``radius`` (exact up to ties and
    float32 rounding at the boundaries), and Jensen's r^2."""
    dr.eval(nb)  # one kernel for all the slots (else one per slot read)
    index = np.stack([i.numpy() for i in nb.index], 1).astype(np.int64)
    d2 = np.stack([d.numpy() for d in nb.d2], 1).astype(np.float64)
    count, r2 = nb.count.numpy(), nb.r2.numpy()
    P64, Q64 = P.astype(np.float64), Q.astype(np.float64)
    ref_d, _ = cKDTree(P64).query(Q64, k=k, distance_upper_bound=radius)
    ref_d = np.asarray(ref_d).reshape(len(Q), k) ** 2
    slots = np.arange(k)[None, :]
    valid = slots < count[:, None]
    # Slots past count are empty; the others name distinct points at the given distance.
    assert np.all(index[~valid] == INVALID) and np.all(np.isinf(d2[~valid]))
    safe = np.where(valid, index, 0)
    assert np.all(safe < len(P))
    true_d2 = ((P64[safe] - Q64[:, None, :]) ** 2).sum(-1)
    assert np.allclose(np.where(valid, d2, 0), np.where(valid, true_d2, 0),
                       rtol=1e-5, atol=1e-12)
    for row, c in zip(index, count, strict=True):
        assert len(np.unique(row[:c])) == c
    # Same distances as brute force, slot by slot once sorted.
    ours = np.sort(np.where(valid, true_d2, np.inf), 1)
    ref_n = np.isfinite(ref_d).sum(1)
    tol = 1e-5 * np.maximum(ref_d, 1e-12)
    both = np.isfinite(ours) & np.isfinite(ref_d)
    gap = np.abs(np.where(both, ours, 0) - np.where(both, ref_d, 0))
    assert np.all(gap <= tol + 1e-12)
    # A count differs only where a point lies on the search sphere (float32 rounding).
    differ = count != ref_n
    r2_lim = radius * radius
    if differ.any():
        edge = np.where(count > ref_n, ours.max(1, where=valid, initial=0),
                        ref_d.max(1, where=np.isfinite(ref_d), initial=0))
        assert np.allclose(edge[differ], r2_lim, rtol=1e-5), "a count differs"
    # Jensen's disc: the k-th distance when k were found, else the maximum radius.
    kth = np.where(valid, d2, 0).max(1)
    assert np.allclose(r2, np.where(count == k, kth, r2_lim), rtol=1e-6)


# ---- Tree structure ----
def check_balanced(P, tree: KDTree):
    n = len(P)
    assert tree.size == n and tree.depth == math.ceil(math.log2(n + 1))
    point, axis = tree.point.numpy().astype(np.int64), tree.axis.numpy().astype(np.int64)
    assert np.array_equal(np.sort(point), np.arange(n))  # every point once
    pos = np.stack([c.numpy() for c in tree.position], 1)
    assert np.array_equal(pos, P[point])
    assert np.array_equal(tree.split.numpy(), pos[np.arange(n), axis])
    # Each node's point is a median of its subtree along its axis: the left subtree lies
    # at or below it, the right one at or above it (the left-balanced layout fixes the
    # subtree sizes). Bounds are pushed down a level at a time.
    lo = np.full((n, 3), -np.inf, np.float32)
    hi = np.full((n, 3), np.inf, np.float32)
    i = np.arange(1, n)
    parent = (i - 1) // 2
    for level in range(1, tree.depth):
        sel = (i + 1).astype(np.int64) >> level == 1  # nodes of this level
        c, p = i[sel], parent[sel]
        lo[c], hi[c] = lo[p], hi[p]
        left = c == 2 * p + 1
        a = axis[p]
        hi[c[left], a[left]] = pos[p[left], a[left]]
        lo[c[~left], a[~left]] = pos[p[~left], a[~left]]
    assert np.all(pos >= lo) and np.all(pos <= hi)
    # Every node splits along the axis of its subtree's largest extent (the points'
    # spread, not the cell's: see rtref.photon.kdtree), bounds gathered bottom-up.
    sub_lo, sub_hi = pos.copy(), pos.copy()
    for c in range(n - 1, 0, -1):
        p = (c - 1) // 2
        sub_lo[p] = np.minimum(sub_lo[p], sub_lo[c])
        sub_hi[p] = np.maximum(sub_hi[p], sub_hi[c])
    inner = np.arange(n) < n // 2  # the nodes with a child
    assert np.array_equal(axis[inner], np.argmax(sub_hi - sub_lo, 1)[inner])
    assert axis[0] == np.argmax(P.max(0) - P.min(0))


KINDS = ["uniform", "clustered", "duplicates", "plane", "line"]


@pytest.mark.parametrize("kind", KINDS)
def test_balanced(kind):
    rng = np.random.default_rng(1)
    for n in (1, 2, 3, 4, 5, 6, 7, 8, 31, 32, 33, 1000, 4097):
        P = cloud(kind, n, rng)
        check_balanced(P, KDTree.build(device(P)))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("k", [1, 5, 50])
def test_knn_matches_brute_force(kind, k):
    rng = np.random.default_rng(2)
    P = cloud(kind, 3000, rng)
    tree = KDTree.from_numpy(P)
    Q = queries(P, 600, rng)
    # the radius where about k points are found (2-D density for the flat clouds)
    small = {"plane": np.sqrt(k / (np.pi * 3000)), "line": k / 3000 / 2}.get(
        kind, np.cbrt(3 * k / (4 * np.pi * 3000)))
    for radius in (float(small), math.inf):
        check_knn(P, Q, k, radius, knn(tree, device(Q), k, radius))


def test_small_trees_and_many_neighbours():
    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 7, 9):
        P = cloud("uniform", n, rng)
        Q = queries(P, 40, rng)
        check_knn(P, Q, 5, math.inf, knn(KDTree.from_numpy(P), device(Q), 5))


def test_per_lane_radius_and_active_mask():
    rng = np.random.default_rng(4)
    P = cloud("uniform", 2000, rng)
    Q = queries(P, 256, rng)
    radius = rng.uniform(0.01, 0.2, 256).astype(np.float32)
    active = rng.random(256) < 0.7
    nb = knn(KDTree.from_numpy(P), device(Q), 5, Float(radius), Bool(active))
    count = nb.count.numpy()
    assert np.all(count[~active] == 0)
    for j in np.flatnonzero(active)[:40]:
        sub = [UInt32(int(j))]
        one = type(nb)([dr.gather(UInt32, i, sub[0]) for i in nb.index],
                       [dr.gather(Float, d, sub[0]) for d in nb.d2],
                       dr.gather(UInt32, nb.count, sub[0]), dr.gather(Float, nb.r2, sub[0]))
        check_knn(P, Q[j:j + 1], 5, float(radius[j]), one)


def test_equidistant_points_fill_the_buffer():
    """Every point at the same distance from the query (a sphere around it): all are
    candidates at once, squeezes split ties by index, and every buffer block past k is
    filled (the blocks that squeezes skip when empty, see rtref.photon.knn)."""
    rng = np.random.default_rng(7)
    d = rng.normal(size=(500, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    P = np.round(d * 64) / 64 + 0.5  # duplicates too: many points on a lattice
    P = P.astype(np.float32)
    tree = KDTree.from_numpy(P)
    Q = np.full((64, 3), 0.5, np.float32)
    Q[32:] += rng.normal(0, 0.05, (32, 3)).astype(np.float32)
    for k in (1, 5, 50):
        check_knn(P, Q, k, math.inf, knn(tree, device(Q), k))
        check_knn(P, Q, k, 1.0, knn(tree, device(Q), k, 1.0))


@pytest.mark.parametrize("kind", KINDS)
def test_nearest_with_a_filter_matches_brute_force(kind):
    """``nearest``: the nearest point within the radius among those a filter accepts
    (here: an even index, or any point), as brute force finds it."""
    rng = np.random.default_rng(8)
    P = cloud(kind, 3000, rng)
    tree = KDTree.from_numpy(P)
    Q = queries(P, 600, rng)
    P64, Q64 = P.astype(np.float64), Q.astype(np.float64)
    d2_all = ((Q64[:, None, :] - P64[None, :, :]) ** 2).sum(-1)
    even = dr.arange(UInt32, len(P)) % 2 == 0
    for radius in (0.05, math.inf):
        for accept, ok in ((None, np.ones(len(P), bool)),
                           (lambda i, m: dr.gather(Bool, even, i, m), np.arange(len(P)) % 2 == 0)):
            index, d2 = nearest(tree, device(Q), radius, accept)
            index, d2 = index.numpy().astype(np.int64), d2.numpy()
            ref = np.where(ok[None, :] & (d2_all < radius * radius), d2_all, np.inf).min(1)
            found = index != INVALID
            # none found only where none lies within the radius (up to float32 rounding
            # of a point on the search sphere)
            edge = np.isclose(ref, radius**2, rtol=1e-5)
            assert np.all((found == np.isfinite(ref)) | edge)
            assert np.all(ok[index[found]])
            true = d2_all[found, index[found]]
            assert np.allclose(d2[found], true, rtol=1e-5, atol=1e-12)
            both = np.isfinite(ref[found])
            assert np.allclose(true[both], ref[found][both], rtol=1e-5, atol=1e-12)
            assert np.all(np.isinf(d2[~found]))


# ---- Symbolic and evaluated loops agree (local memory, see the module's docstring) ----
def test_symbolic_and_evaluated_loops_agree():
    rng = np.random.default_rng(5)
    P = cloud("clustered", 20000, rng)
    tree = KDTree.from_numpy(P)
    # near the cloud only: an evaluated loop launches a kernel per iteration
    Q = (P[rng.integers(0, 20000, 2048)] + rng.normal(0, 0.02, (2048, 3))).astype(np.float32)
    radius = float(np.cbrt(3 * 50 / (4 * np.pi * 20000)))
    cases = ((50, radius), (5, math.inf))
    results = []
    for symbolic in (True, False):
        with dr.scoped_set_flag(dr.JitFlag.SymbolicLoops, symbolic):
            for k, r in cases:
                nb = knn(tree, device(Q), k, r)
                dr.eval(nb.index, nb.d2, nb.count, nb.r2)
                check_knn(P, Q, k, r, nb)
                results.append([a.numpy() for a in nb.index + nb.d2 + [nb.count, nb.r2]])
    for sym, ev in zip(results[:2], results[2:], strict=True):
        for a, b in zip(sym, ev, strict=True):
            assert np.array_equal(a, b)


def test_local_memory_needs_a_full_width_index():
    """The workaround the query relies on: a local-memory write index that starts at
    full width keeps the lanes' slots apart in a symbolic loop (in Dr.Jit 1.5 one that
    starts as ``UInt32(0)`` does not: see rtref.photon.knn)."""
    rng = np.random.default_rng(6)
    N, C = 256, 16
    vals = rng.random((N, C)).astype(np.float32)
    keep = rng.random((N, C)) < 0.5
    buf = dr.alloc_local(Float, C)
    for j in range(C):
        buf[j] = Float(vals[:, j])
    flags, lane = Bool(keep.ravel()), dr.arange(UInt32, N)

    def body(j, w, buf):  # compact the kept values to the front, per lane
        take = dr.gather(Bool, flags, lane * C + j)
        buf.write(buf[j], w, take)
        return j + 1, dr.select(take, w + 1, w), buf

    _, _, buf = dr.while_loop((UInt32(0), dr.zeros(UInt32, N), buf),
                              lambda j, w, b: j < C, body)
    out = np.stack([buf[j].numpy() for j in range(C)], 1)
    for i in range(N):
        assert np.array_equal(out[i, : keep[i].sum()], vals[i][keep[i]])


# ---- Edge cases ----
def test_empty_tree_and_bad_input():
    tree = KDTree.from_numpy(np.zeros((0, 3), np.float32))
    assert tree.size == 0 and tree.depth == 0
    nb = knn(tree, device(np.zeros((4, 3), np.float32)), 3, 1.0)
    assert np.all(nb.count.numpy() == 0) and np.allclose(nb.r2.numpy(), 1.0)
    with pytest.raises(ValueError, match="finite"):
        KDTree.from_numpy(np.array([[0, 0, np.nan]], np.float32))
    with pytest.raises(ValueError, match="positive"):
        knn(KDTree.from_numpy(np.zeros((2, 3), np.float32)),
            device(np.zeros((1, 3), np.float32)), 0)
