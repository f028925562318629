"""SPPM's hash grid (rtref.photon.grid): a range query visits exactly the photons within
the radius, each once, against brute force over every photon; and its 27 cells are one
symbolic loop.

What would make these fail: a neighbour cell left out (photons near a cell's face are
missed), a slot visited twice where two of the 27 cells hash to it (photons counted
twice), a wrong cell size (photons beyond ``r`` or missing), or the cells unrolled in
Python (``visit`` traced 27 times, and compiled 27 times into the kernel).
"""

from __future__ import annotations

import numpy as np

from rtref.core.backend import Array3f, Bool, Color3f, Float, UInt32, dr, from_numpy
from rtref.photon.grid import HashGrid
from rtref.photon.trace import Photons


def _vec(a: np.ndarray) -> Array3f:
    return Array3f(*(from_numpy(Float, np.ascontiguousarray(a[:, c])) for c in range(3)))


def _photons(p: np.ndarray) -> Photons:
    n = len(p)
    zero = dr.zeros(Float, n)
    return Photons(_vec(p), Color3f(zero, zero, zero), _vec(np.tile([0.0, 0, 1], (n, 1))),
                   _vec(np.tile([0.0, 0, 1], (n, 1))), dr.zeros(UInt32, n),
                   dr.zeros(UInt32, n), dr.zeros(UInt32, n))


def _query(grid, q, r, active=True):
    """Per query: photons visited, and the sum of their indices (as float64 on host)."""
    calls = []

    def visit(state, j, near):
        calls.append(1)
        count, total = state
        return (count + dr.select(near, 1, 0),
                total + dr.select(near, Float(j), 0.0))

    n = dr.width(q)
    count, total = grid.gather(q, r, visit, (dr.zeros(UInt32, n), dr.zeros(Float, n)),
                               Bool(active))
    dr.eval(count, total)
    return np.asarray(count), np.asarray(total, np.float64), len(calls)


def test_range_query_visits_each_photon_within_r_once():
    rng = np.random.default_rng(3)
    # A cloud with a dense clump (many photons per cell) and photons on cell faces.
    p = np.concatenate([rng.uniform(-1, 1, (3000, 3)), rng.normal(0.2, 0.03, (1000, 3)),
                        np.round(rng.uniform(-1, 1, (500, 3)) / 0.25) * 0.25])
    cell = 0.25
    grid = HashGrid(_photons(p), cell)
    q = np.concatenate([rng.uniform(-1.1, 1.1, (600, 3)), rng.normal(0.2, 0.05, (200, 3))])
    r = rng.uniform(0.02, cell, len(q))
    count, total, _ = _query(grid, _vec(q), from_numpy(Float, r))
    # Brute force in the grid's precision and order of photons (it sorts them).
    pos = np.stack([np.asarray(grid.photons.position[c]) for c in range(3)], 1)
    d2 = ((pos[None, :, :].astype(np.float32) - q[:, None, :].astype(np.float32)) ** 2
          ).sum(2, dtype=np.float32)
    near = d2 <= (r.astype(np.float32) ** 2)[:, None]
    assert near.sum() > 20_000  # the queries do find photons, many per query
    assert np.array_equal(count, near.sum(1))
    idx = np.arange(pos.shape[0], dtype=np.float64)
    assert np.allclose(total, near @ idx, rtol=1e-5)


def test_inactive_queries_visit_nothing():
    rng = np.random.default_rng(4)
    grid = HashGrid(_photons(rng.uniform(-1, 1, (500, 3))), 0.3)
    q = rng.uniform(-1, 1, (64, 3))
    active = Bool(from_numpy(UInt32, (np.arange(64) % 2).astype(np.uint32)) != 0)
    count, _, _ = _query(grid, _vec(q), Float(0.3), active)
    assert count[0::2].sum() == 0 and count[1::2].sum() > 0


def test_the_cells_are_one_symbolic_loop():
    rng = np.random.default_rng(5)
    grid = HashGrid(_photons(rng.uniform(-1, 1, (200, 3))), 0.3)
    _, _, calls = _query(grid, _vec(rng.uniform(-1, 1, (16, 3))), Float(0.3))
    assert calls <= 2, f"visit traced {calls} times (unrolled cells trace it 27 times)"


def test_a_grid_of_one_photon_or_none_finds_exactly_those():
    """Padded to two photons (no kernel of width one): the dummies are never found.
    What would make it fail: a dummy within reach of a query, or counted."""
    rng = np.random.default_rng(6)
    q = rng.uniform(-0.2, 0.2, (32, 3))
    one = HashGrid(_photons(np.zeros((1, 3))), 0.5)
    count, total, _ = _query(one, _vec(q), Float(0.5))
    inside = (q ** 2).sum(1) <= 0.25
    assert inside.all() and np.array_equal(count, inside.astype(np.uint32))
    assert np.all(total == 0)  # the one photon is photon 0 in the grid's order
    none = HashGrid(_photons(np.zeros((0, 3))), 0.5)
    count, _, _ = _query(none, _vec(q), Float(0.5))
    assert count.sum() == 0 and len(none.photons) == 2
    # A mask that keeps one photon of three.
    kept = HashGrid(_photons(np.array([[9.0, 9, 9], [0, 0, 0], [9, 9, 9]])), 0.5,
                    Bool(from_numpy(UInt32, np.array([0, 1, 0], np.uint32)) != 0))
    count, _, _ = _query(kept, _vec(q), Float(0.5))
    assert np.array_equal(count, inside.astype(np.uint32))
