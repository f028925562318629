"""How photon mapping's bias falls with the photon count, on synthetic photon maps.

Two claims of the bias model (rtref.validation.bias_model, rtref.photon.estimate):

- with a maximum search distance that shrinks as ``N^-1/2`` (as the verdict's budgets
  shrink it, :func:`rtref.validation.biased.budget_options`) the light the capped disc
  blurs past an edge of the photons falls with the count; with a fixed cap (``radius``
  at every count) it stays;
- where a k-nearest disc crosses an edge onto a perpendicular wall, the bias over a
  band along the edge is ``O(r)``: it halves when the photons grow fourfold (an
  ``O(r^2)`` bias would fall to a quarter).

Photons of equal power lie uniformly (a fixed count per map, seeded) on a floor
``z = 0`` and, for the second claim, a wall ``x = 0``; the estimate's ratio to the
floor's exact radiance is averaged over a grid of queries.
"""

from __future__ import annotations

import numpy as np

from helpers import lit_floor
from rtref.core.backend import Array3f, Bool, Color3f, Float, UInt32
from rtref.materials.bsdf import SurfaceBSDF
from rtref.photon.estimate import PhotonMap
from rtref.photon.trace import DIRECT, Photons

K = 50
RADIUS = 0.1  # the maximum search distance at 10^5 photons


def shrinking(radius: float, n: int) -> float:
    """``radius`` at 10^5 photons, shrunk as ``n^-1/2``."""
    return radius * (100_000 / n) ** 0.5


def photons(points: np.ndarray, normals: np.ndarray, power: float) -> Photons:
    n = len(points)
    f = [Float(points[:, i].astype(np.float32)) for i in range(3)]
    nn = [Float(normals[:, i].astype(np.float32)) for i in range(3)]
    return Photons(Array3f(*f), Color3f(Float(np.full(n, power, np.float32))),
                   Array3f(*nn), Array3f(*nn), UInt32(np.full(n, DIRECT, np.uint32)),
                   UInt32(np.zeros(n, np.uint32)), UInt32(np.ones(n, np.uint32)))


def estimate(pm: PhotonMap, q: np.ndarray, radius: float) -> np.ndarray:
    """The estimate at floor points ``q`` (n, 2) over the floor's uniform radiance."""
    dev, m = lit_floor()
    p = Array3f(Float(q[:, 0].astype(np.float32)), Float(q[:, 1].astype(np.float32)),
                Float(np.zeros(len(q), np.float32)))
    n = Array3f(0.0, 0.0, 1.0)
    L = pm.radiance(SurfaceBSDF(dev.effects), m, n, n, p, n, K, radius, Bool(True))
    return np.asarray(L.x)


def half_plane_leak(N: int, seed: int, scaled: bool) -> float:
    """Photons on the floor at ``-2 < x < 0``, ``|y| < 2`` (density N / 8, radiance
    ``rho / pi`` per unit density): the light estimated on the dark side ``0 < x < 1``,
    integrated over x, in units of the lit side's radiance times length."""
    from helpers import FLOOR_RHO

    rng = np.random.default_rng(seed)
    pts = np.zeros((N, 3))
    pts[:, 0] = rng.uniform(-2, 0, N)
    pts[:, 1] = rng.uniform(-2, 2, N)
    up = np.tile([0.0, 0.0, 1.0], (N, 1))
    # Irradiance 1 on the lit side: N photons over 8 units^2, each of power 8 / N.
    pm = PhotonMap(photons(pts, up, 8.0 / N), (DIRECT,))
    x = (np.arange(100) + 0.5) / 100
    y = np.linspace(-1, 1, 41)
    q = np.stack(np.meshgrid(x, y), -1).reshape(-1, 2)
    R = shrinking(RADIUS, N) if scaled else RADIUS
    return float(estimate(pm, q, R).mean() / (FLOOR_RHO / np.pi))  # x-extent is 1


def test_the_capped_blur_falls_with_the_photon_count():
    """At 5000 and 20000 photons fewer than k lie within the fixed cap 0.1 on the dark
    side of the edge, so the capped disc sets the blur there. The light spread past the
    edge, integrated across it, is 0.020 and 0.021 with a fixed cap (measured: ratio
    1.04), and halves with the scaled one (0.083, 0.041: 0.50, as r ~ N^-1/2). What would make
    it fail: a maximum search distance that does not shrink with the photon count."""
    from rtref.validation.biased import budget_options

    # The verdict's budgets shrink it so: half the distance at four times the photons.
    opts = budget_options("photon", {"photons": 5000}, 20000, shrinking(RADIUS, 5000))
    assert abs(opts["radius"] - shrinking(RADIUS, 20000)) < 1e-12
    scaled = [np.mean([half_plane_leak(n, s, True) for s in range(2)]) for n in (5000, 20000)]
    fixed = [np.mean([half_plane_leak(n, s, False) for s in range(2)]) for n in (5000, 20000)]
    print(f"leak scaled {scaled}, ratio {scaled[1] / scaled[0]:.3f}; "
          f"fixed {fixed}, ratio {fixed[1] / fixed[0]:.3f}")
    assert 0.4 < scaled[1] / scaled[0] < 0.62
    assert fixed[1] / fixed[0] > 0.85  # the old estimator: the test above would fail


def corner_band_bias(N: int, seed: int) -> float:
    """About N photons each, of equal density, on the floor ``0 < x < 1``, ``|y| < 3``
    and the wall ``x = 0``, ``0 < z < 1``: the estimate's mean relative error over the floor's band
    ``0 < x < 0.25``, ``|y| < 2``, along the edge."""
    from helpers import FLOOR_RHO

    rng = np.random.default_rng(seed)
    floor = np.stack([rng.uniform(0, 1, N), rng.uniform(-3, 3, N), np.zeros(N)], -1)
    wall = np.stack([np.zeros(N), rng.uniform(-3, 3, N), rng.uniform(0, 1, N)], -1)
    normals = np.concatenate([np.tile([0.0, 0.0, 1.0], (N, 1)),
                              np.tile([1.0, 0.0, 0.0], (N, 1))])
    pm = PhotonMap(photons(np.concatenate([floor, wall]), normals, 6.0 / N), (DIRECT,))
    # The band's own photon count varies from map to map (0.8 % at 10^5): the error
    # is taken against that count's density, which the estimate sums in the interior.
    inside = (floor[:, 0] < 0.25) & (np.abs(floor[:, 1]) < 2)
    count = inside.sum() / (N * (0.25 * 4) / 6)
    x = (np.arange(50) + 0.5) / 200
    y = np.linspace(-2, 2, 161)
    q = np.stack(np.meshgrid(x, y), -1).reshape(-1, 2)
    return float(estimate(pm, q, shrinking(RADIUS, 2 * N)).mean() / (FLOOR_RHO / np.pi)
                 - count)


def test_a_disc_across_an_edge_has_a_first_order_bias():
    """Along the edge where the floor meets a wall, the band within 0.25 of it is
    -2.48 % at 10^5 photons per surface and -1.27 % at 4 x 10^5 (measured, 3 maps each;
    r_k ~ 0.031 and 0.015): the ratio is 0.51, the O(r) of a disc whose area is not
    the floor's (the continuum, area cut off alone: -0.21 r / 0.25 = -2.6 % of the
    band), not the 0.25 of an O(r^2) bias, which the one-term model assumed. What would
    make it fail: an edge bias of another order (the model's first term is wrong)."""
    b = [np.mean([corner_band_bias(n, s) for s in range(3)]) for n in (100_000, 400_000)]
    print(f"band bias {b}, ratio {b[1] / b[0]:.3f}")
    assert b[0] < -0.02
    assert 0.42 < b[1] / b[0] < 0.58
