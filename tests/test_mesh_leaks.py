"""Rays at the edges and vertices of closed meshes do not leak (rtref.robustness.mesh_leaks,
which the README's figures run with 10^7 rays in both precisions)."""

import numpy as np

from rtref.robustness.mesh_leaks import count_leaks, octasphere


def test_no_ray_leaks_through_a_closed_mesh():
    v, f = octasphere(4)
    r = count_leaks(v, f, 200_000, seed=1)
    assert r["rays"] == 200_000
    assert r["leaks_inside"] == 0 and r["leaks_outside"] == 0, r


def test_an_open_mesh_leaks():
    """The control: without one face, the rays aimed at it leave through the hole."""
    v, f = octasphere(4)
    r = count_leaks(v, np.delete(f, 0, axis=0), 200_000, seed=1)
    assert r["leaks_inside"] > 0, r
