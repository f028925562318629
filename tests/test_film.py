"""The film's per-pixel variance of the mean (rtref.film)."""

import numpy as np
import pytest

from helpers import scene_of
from rtref.backend import Color3f
from rtref.device import build
from rtref.film import render_film


def test_variance_survives_a_large_mean():
    """Samples 1000 + 0.01 u, u uniform: the variance of one sample is 1e-4 / 12 and of the
    mean over 64 samples 1.3e-7. Accumulated as E[L^2] - E[L]^2 in float32 it drowned in
    the rounding of L^2 ~ 1e6 (spacing 0.06); Welford's update within passes and Chan's
    between them keep it. The mean over 192 pixels of a 63-dof sample variance has a
    relative standard deviation of 1.3% (Welford's, 63 dof); the film reports the
    second-difference estimate (27 dof): 2 %, and 6 % is 3 of them."""
    dev = build(scene_of(), 16, 12)

    def radiance(scene, ray, rng, active):
        return Color3f(1000.0 + 0.01 * rng.next_float32())

    film = render_film(dev, radiance, 64, "stochastic", 8, 1, seed=4)
    var = np.asarray(film.variance, dtype=np.float64)
    assert abs(np.mean(var) / (1e-4 / 12 / 64) - 1) < 0.06
    # The mean: 1000.005 with a standard deviation of 0.01 / sqrt(12 * 64) per pixel;
    # 5 of them over 576 values (false failure ~3e-4), plus float32's spacing at 1000.
    np.testing.assert_allclose(np.asarray(film.image), 1000.005,
                               atol=5 * 0.01 / np.sqrt(12 * 64) + 6.1e-5)


# ---- The variance of a stratified pixel's mean ----
SEEDS = 48


def _gradient(scene, ray, rng, active):
    """Radiance that varies across a pixel (a steep ramp in the ray's direction, ~30
    per pixel side) plus independent noise of variance 1/12: stratification removes
    most of the ramp's variance from the mean, none of the noise's."""
    return Color3f(1000.0 * ray.d.y + 500.0 * ray.d.z + rng.next_float32())


def _spread_over_reported(radiance, spp, aa="stochastic", rays=1, plots=None):
    """Sum over pixels of the seed-to-seed variance of the pixel means, over the sum
    of the film's reported variance of the mean (averaged over the seeds): 1 where the
    reported variance is right."""
    from rtref.camera import grid_size

    dev = build(scene_of(), 8, 6)
    g = plots or grid_size(spp, rays)
    films = [render_film(dev, radiance, spp, aa, g, rays, seed=s) for s in range(SEEDS)]
    means = np.array([np.asarray(f.image, np.float64) for f in films])
    reported = np.array([np.asarray(f.variance, np.float64) for f in films])
    return means.var(axis=0, ddof=1).sum() / reported.mean(axis=0).sum(), films[0]


@pytest.mark.parametrize("spp, rays", [(16, 1), (64, 1), (20, 1), (32, 2), (4, 1)])
def test_stratified_variance_matches_the_seed_to_seed_spread(spp, rays):
    """A ramp across the pixel plus noise: the film's variance of the mean against the
    variance of the means over 48 seeds. 48 pixel means of 48 seeds: the spread's sum
    over 48 pixels of 47-dof estimates has a relative standard deviation of
    sqrt(2 / (47 * 48)) = 3 %; 15 % is 5 of them. The sample variance over all rays
    (what the film reported before) counts the ramp and gives 0.016-0.25 here; pairs of
    neighbouring cells instead of second differences 0.17-0.53. 20 spp: 16 stratified
    rays and 4 uniform ones; 32 spp with 2 rays per cell: pairs within a cell; 4 spp: a
    2 x 2 grid, pairs of neighbouring cells, which err high (0.17: below 1, not above)."""
    ratio, film = _spread_over_reported(_gradient, spp, rays=rays)
    if spp == 4:
        assert ratio < 1.15, ratio
    else:
        assert abs(ratio - 1) < 0.15, ratio
    assert film.dof is not None and film.variance_dof < spp - 1


def test_independent_rays_keep_the_sample_variance():
    """Rays through the pixel centre are independent: the sample variance, n - 1 dof."""
    ratio, film = _spread_over_reported(_gradient, 16, aa="none")
    assert abs(ratio - 1) < 0.15, ratio
    assert film.dof is None and film.variance_dof == 15


@pytest.mark.parametrize("g", [3, 4, 5, 8, 32])
def test_second_difference_dof_is_satterthwaites(g):
    """The closed form against the eigenvalues of the quadratic form of one row's
    overlapping second differences, and the count against an enumeration of the rays."""
    from rtref.film import Differences, _second_difference_dof

    rows = np.zeros((g - 2, g))
    for j in range(g - 2):
        rows[j, j:j + 3] = (1.0, -2.0, 1.0)
    lam = np.linalg.eigvalsh(rows.T @ rows)
    assert _second_difference_dof(g) == pytest.approx(lam.sum() ** 2 / (lam**2).sum())
    spp = g * g + 3
    d = Differences.of("stochastic", g, 1, spp)
    assert d.stratified == g * g
    assert d.count == sum(1 for j in range(d.stratified) if j % d.period >= d.start)
    assert d.dof == pytest.approx(g * _second_difference_dof(g))


@pytest.mark.parametrize("aa, plots, spp", [("stochastic", 8, 16), ("super", 4, 2),
                                            ("stochastic", 1, 2)])
def test_layouts_without_differences_keep_the_sample_variance(aa, plots, spp):
    """More cells than rays (no full grid: every ray is uniform over the pixel), or too
    few rays to difference: the sample variance, with spp - 1 dof (a plan with no
    differences divided by zero)."""
    from rtref.film import Differences

    plan = Differences.of(aa, plots, 1, spp)
    assert plan is None or plan.count > 0
    dev = build(scene_of(), 4, 3)
    film = render_film(dev, _gradient, spp, aa, plots, 1, seed=0)
    var = np.asarray(film.variance)
    assert np.all(np.isfinite(var)) and np.all(var > 0)
    if plan is None:
        assert film.variance_dof == spp - 1
