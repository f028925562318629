"""The BVH: its build's invariants, and closest and any hits through it against brute
force over every primitive (the unrolled/looped scan of rtref.geometry.scene_geometry).

Fails if a box culls a primitive it contains (wrong bounds, a wrong miss link, a leaf
slot skipped), if the closest hit is not the nearest one (culling by the wrong t), or
if the any-hit query stops at a box instead of a primitive."""

from __future__ import annotations

import numpy as np
import pytest

from rtref.core.backend import Array3f, Bool, Float, Matrix3f, UInt32, dr, from_numpy
from rtref.geometry.bvh_build import LEAF_MAX, build_host
from rtref.geometry.quadrics import SphereGroup
from rtref.geometry.ray import Ray
from rtref.geometry.scene_geometry import SceneGeometry
from rtref.geometry.triangles import TriangleGroup


def _vec(a):
    return Array3f(*(from_numpy(Float, np.ascontiguousarray(a[:, c])) for c in range(3)))


def _spheres(rng, n):
    c = rng.uniform(-4, 4, (n, 3))
    r = rng.uniform(0.05, 0.4, n)
    eye = np.tile(np.eye(3).reshape(1, 9), (n, 1))
    R = Matrix3f([[from_numpy(Float, eye[:, 3 * i + j]) for j in range(3)] for i in range(3)])
    return SphereGroup(rotation=R, position=_vec(c), material=dr.arange(UInt32, n), count=n,
                       radius=from_numpy(Float, r))


def _triangles(rng, n, first_material):
    p = rng.uniform(-4, 4, (n, 1, 3)) + rng.uniform(-0.4, 0.4, (n, 3, 3))
    return TriangleGroup.from_numpy(p.reshape(-1, 3), np.arange(3 * n).reshape(n, 3),
                                    first_material + np.arange(n))


def _rays(rng, m):
    o = rng.uniform(-6, 6, (m, 3))
    target = rng.uniform(-3, 3, (m, 3))
    d = target - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tmax = np.where(rng.random(m) < 0.3, rng.uniform(0.5, 8, m), np.inf)
    return Ray(_vec(o), _vec(d), from_numpy(Float, tmax))


def _geometry(groups, brute: bool):
    import rtref.geometry.scene_geometry as sg

    if not brute:
        return SceneGeometry(groups)
    limit = sg.UNROLL_LIMIT
    try:
        # Every primitive unrolled: the straight scan, no BVH.
        sg.UNROLL_LIMIT = max(g.count for g in groups)
        return SceneGeometry(groups)
    finally:
        sg.UNROLL_LIMIT = limit


@pytest.mark.parametrize("seed", [1, 2])
def test_bvh_closest_and_any_hit_equal_brute_force(seed):
    rng = np.random.default_rng(seed)
    groups = [_spheres(rng, 90), _triangles(rng, 120, 90)]
    ray = _rays(rng, 4000)
    active = Bool(from_numpy(UInt32, (rng.random(4000) < 0.9).astype(np.uint32)) != 0)
    fast, slow = _geometry(groups, brute=False), _geometry(groups, brute=True)
    assert all(b is not None for b in fast.bvh) and all(b is None for b in slow.bvh)
    a, b = fast.intersect(ray, active), slow.intersect(ray, active)
    valid_a, valid_b = np.asarray(a.valid), np.asarray(b.valid)
    assert valid_b.sum() > 500  # the rays do hit things
    assert np.array_equal(valid_a, valid_b)
    assert np.array_equal(np.asarray(a.t)[valid_b], np.asarray(b.t)[valid_b])
    assert np.array_equal(np.asarray(a.material)[valid_b], np.asarray(b.material)[valid_b])
    occ_a, occ_b = np.asarray(fast.occluded(ray, active)), np.asarray(slow.occluded(ray, active))
    assert 200 < occ_b.sum() and np.array_equal(occ_a, occ_b)
    # One ``active`` value for every ray (a width of 1).
    a, b = fast.intersect(ray, Bool(True)), slow.intersect(ray, Bool(True))
    assert np.array_equal(np.asarray(a.t), np.asarray(b.t))
    assert np.array_equal(np.asarray(fast.occluded(ray, Bool(True))),
                          np.asarray(slow.occluded(ray, Bool(True))))


@pytest.mark.parametrize("n", [1, 5, 300, 5000])
def test_build_invariants(n):
    """Every primitive in exactly one leaf; every node's box contains its primitives'
    boxes and its children's; miss links skip exactly the subtree."""
    rng = np.random.default_rng(n)
    c = rng.uniform(-10, 10, (n, 3))
    if n == 300:
        c[:100] = c[0]  # coincident centroids: the median fallback
    half = rng.uniform(0, 0.5, (n, 3))
    lo, hi = c - half, c + half
    h = build_host(lo, hi)
    m = len(h.nodes)
    count, first = h.count.astype(int), h.first.astype(int)
    assert count.max() <= LEAF_MAX
    slots = np.concatenate([np.arange(f, f + k) for f, k in zip(first, count, strict=True)
                            if k > 0])
    assert np.array_equal(np.sort(slots), np.arange(n))
    assert np.array_equal(np.sort(h.order), np.arange(n))
    miss = np.where(h.miss == 0xFFFFFFFF, m, h.miss).astype(int)
    assert miss[0] == m  # the root's subtree is the whole tree
    for i in range(m):
        assert miss[i] > i
        if count[i] > 0:  # a leaf: its primitives lie in its box; its subtree is itself
            prims = h.order[first[i]:first[i] + count[i]]
            assert np.all(h.lo[i] <= lo[prims]) and np.all(h.hi[i] >= hi[prims])
            assert miss[i] == i + 1
        else:  # an inner node: two children tile its subtree and lie in its box
            left, right = i + 1, miss[i + 1]
            assert right < miss[i] and miss[right] == miss[i]
            for c in (left, right):
                assert np.all(h.lo[i] <= h.lo[c]) and np.all(h.hi[i] >= h.hi[c])


def test_step_counts_are_the_walk_of_the_tree():
    """``count=True`` gives each lane its traversal's iterations: one a box test, a hit
    leaf's first slot sharing its box's iteration, one for each further slot. Checked
    against that walk of the same tree on the host, with the kernel's arithmetic (its
    precision, the widened far distance), for shadow rays that every primitive lets
    through (so every box the ray meets is visited). Fails if the counter misses
    iterations or counts a lane's idle ones (the benchmarks' figures of work per ray)."""
    from rtref.core.backend import NUMPY_FLOAT
    from rtref.geometry.bvh import _WIDEN, BVH, END

    rng = np.random.default_rng(7)
    c = rng.uniform(-4, 4, (300, 3))
    half = rng.uniform(0.05, 0.4, (300, 3))
    bvh = BVH.build(c - half, c + half)
    ray = _rays(rng, 500)
    active = Bool(from_numpy(UInt32, (rng.random(500) < 0.8).astype(np.uint32)) != 0)
    found, steps = bvh.any_hit(ray, active, lambda slot, m: Bool(False), "test.steps",
                               count=True)
    assert not np.asarray(found).any()
    h = bvh.host
    lo, hi = h.lo.astype(NUMPY_FLOAT), h.hi.astype(NUMPY_FLOAT)
    o, d = (np.asarray(v, NUMPY_FLOAT).T for v in (ray.o, ray.d))
    tmax, live = np.asarray(ray.tmax, NUMPY_FLOAT), np.asarray(active)
    want = np.zeros(500, np.int64)
    for j in np.flatnonzero(live):
        inv = NUMPY_FLOAT(1) / d[j]
        node = 0
        while node != END:
            t0, t1 = (lo[node] - o[j]) * inv, (hi[node] - o[j]) * inv
            near = np.minimum(t0, t1).max()
            far = np.maximum(t0, t1).min() * NUMPY_FLOAT(_WIDEN)
            hit = near <= far and far > 0 and near < tmax[j]
            leaf = hit and h.count[node] > 0
            want[j] += h.count[node] if leaf else 1
            node = node + 1 if hit and not leaf else h.miss[node]
    got = np.asarray(steps)
    assert want[live].mean() > 10  # the rays cross the tree
    assert np.array_equal(got, want)
