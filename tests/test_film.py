"""The film's per-pixel variance of the mean (rtref.film)."""

import numpy as np

from helpers import scene_of
from rtref.backend import Color3f
from rtref.device import build
from rtref.film import render_film


def test_variance_survives_a_large_mean():
    """Samples 1000 + 0.01 u, u uniform: the variance of one sample is 1e-4 / 12 and of the
    mean over 64 samples 1.3e-7. Accumulated as E[L^2] - E[L]^2 in float32 it drowned in
    the rounding of L^2 ~ 1e6 (spacing 0.06); Welford's update within passes and Chan's
    between them keep it. The mean over 192 pixels of a 63-dof sample variance has a
    relative standard deviation of 1.3%: 6% is 4.6 of them."""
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
