"""Final gathering's precomputed irradiance (rtref.photon.irradiance) is unbiased where
the photon density is uniform, as the estimate it replaces is.

Reference: a floor under a distant, strong point light, nearly uniform irradiance
``E = I h / (h^2 + x^2)^(3/2)`` (tests/test_photon_estimate.py); the table is read at
points spread uniformly over ``|x|, |y| < 4``, so each look-up photon counts by the area
that reads it. Read at the photons that also made the estimates, a photon whose
neighbours are sparse (a low estimate) is read over a larger area: -2.0% at k = 50
(a Poisson process, measured with SciPy), -11% at k = 10.

Run as a script to print the figures: ``PYTHONPATH=src python
tests/test_photon_irradiance.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import floor_points, floor_radiance, lit_floor
from rtref.photon.trace import DIRECT, trace_photons


def table_ratios(ks, seeds, n_photons=400_000, cone=False):
    """The table's Lambert radiance on the floor over its closed form ``rho/pi E(x)``,
    summed over 8192 points uniform in ``|x|, |y| < 4``, per map (seed) and k: an array
    (len(ks), len(seeds))."""
    from rtref.core.backend import Array3f, Bool, UInt32
    from rtref.photon.estimate import PhotonMap
    from rtref.photon.irradiance import PhotonIrradiance

    dev, m = lit_floor()
    q = np.random.default_rng(99).uniform(-4, 4, (8192, 2)).astype(np.float32)
    p, n, truth = floor_points(q), Array3f(0.0, 0.0, 1.0), floor_radiance(q)
    out = np.zeros((len(ks), len(seeds)))
    for j, seed in enumerate(seeds):
        photons, _ = trace_photons(dev, n_photons, seed=seed, max_depth=1)
        pm = PhotonMap(photons, (DIRECT,))
        for i, k in enumerate(ks):
            table = PhotonIrradiance(pm, k, 2.0, cone, max_depth=2)
            L = table.radiance(m, n, p, Array3f(0.0, 0.0, 1.0), 2.0, UInt32(1), Bool(True))
            out[i, j] = np.asarray(L.x).sum() / truth.sum()
    return out


@pytest.mark.parametrize("cone", [False, True])
def test_table_is_unbiased_for_uniform_density(cone):
    """4 independent maps of 4e5 photons, k = 10 and 20: the mean ratio is 1 within
    1.5%. Measured over 6 maps: -0.3% +- 0.4% (k = 10, 50; box and cone alike), so the
    bound is >= 3 standard errors of a 4-map mean. The bias it guards against, look-up
    photons among the estimates' own (one set, the queried photon left out), is -11%
    (k = 10) and -5.5% (k = 20), -2.4% at k = 50, measured; the estimate photons'
    power not divided by their share (3/4): +33%."""
    ks = (10, 20)
    r = table_ratios(ks, range(4), cone=cone)
    for k, vals in zip(ks, r, strict=True):
        assert np.mean(vals) == pytest.approx(1.0, abs=0.015), (k, vals)


def test_table_slots_follow_the_segment_bound():
    """Direct photons have one segment: a bound of 0 segments reads nothing."""
    from rtref.core.backend import Array3f, Bool, UInt32
    from rtref.photon.estimate import PhotonMap
    from rtref.photon.irradiance import PhotonIrradiance

    dev, m = lit_floor()
    photons, _ = trace_photons(dev, 20_000, seed=1, max_depth=1)
    table = PhotonIrradiance(PhotonMap(photons, (DIRECT,)), 10, 2.0, False, max_depth=2)
    p, n = Array3f(0.1, 0.2, 0.0), Array3f(0.0, 0.0, 1.0)
    L = [float(table.radiance(m, n, p, n, 2.0, UInt32(room), Bool(True)).x[0])
         for room in (0, 1, 5)]
    assert L[0] == 0.0 and L[1] > 0.0 and L[2] == L[1]
    # seen from below, the floor's lit side is away: nothing
    below = table.radiance(m, n, p, Array3f(0.0, 0.0, -1.0), 2.0, UInt32(1), Bool(True))
    assert float(below.x[0]) == 0.0


if __name__ == "__main__":
    ks = (10, 50)
    for cone in (False, True):
        r = table_ratios(ks, range(6), cone=cone)
        for k, vals in zip(ks, r, strict=True):
            print(f"table, {'cone' if cone else 'box'}, 4e5 photons, k={k}: ratio "
                  f"{vals.mean():.4f} +- {np.std(vals, ddof=1) / math.sqrt(len(vals)):.4f}")
