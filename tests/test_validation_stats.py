"""The comparison statistics: Welch against SciPy, calibration of the verdict, the trap.

Every statistical check below names its own false-failure probability (the chance that a
correct implementation fails it); all seeds are fixed, so a run is reproducible.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from rtref.validation import metrics
from rtref.validation.rejection import (
    binomial_upper,
    expected_spike_mean,
    rejection_rate,
    spike_estimate,
)
from rtref.validation.stats import (
    Estimate,
    compare,
    rate_power,
    tile_sizes,
    welch,
    z_power,
)

NAIVE = {"cross": False, "local": 0}  # Welch with each render's own variances


def gaussian_estimate(seed: int, shape=(32, 32), n: int = 16, mean=1.0,
                      sd: float = 0.5) -> Estimate:
    """The mean and variance of the mean of ``n`` normal samples per pixel and channel."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(*shape, 3, n)) * sd + np.asarray(mean)[..., None]
    return Estimate(x.mean(-1), x.var(-1, ddof=1) / n, n)


# ---- The Welch test ----


def test_welch_equals_scipy_ttest_ind_unequal_var():
    rng = np.random.default_rng(3)
    xa = rng.normal(0.0, 1.0, size=(6, 5, 3, 5))
    xb = rng.normal(0.3, 2.5, size=(6, 5, 3, 9))
    # float64 samples, no float32 film: no rounding bound (bound=0), so the test is
    # exactly Welch's.
    a = Estimate(xa.mean(-1), xa.var(-1, ddof=1) / 5, 5, bound=0)
    b = Estimate(xb.mean(-1), xb.var(-1, ddof=1) / 9, 9, bound=0)
    c = compare(a, b, block=2, metrics=False, **NAIVE)
    want = sps.ttest_ind(xa, xb, axis=-1, equal_var=False).pvalue
    np.testing.assert_allclose(c.channel_p, want, rtol=1e-10, atol=1e-14)
    # z carries the same two-sided p and the sign of test - ref.
    np.testing.assert_allclose(2 * sps.norm.sf(np.abs(c.channel_z)), want, rtol=1e-8)
    assert np.all(np.sign(c.channel_z) == np.sign(a.mean - b.mean))
    # The pixel map is Sidak over the three channels.
    np.testing.assert_allclose(c.pixel_p, 1 - (1 - want.min(-1)) ** 3, rtol=1e-10)


def test_from_renders_is_mean_and_variance_of_the_mean():
    rng = np.random.default_rng(0)
    renders = [rng.random((4, 3, 3)) for _ in range(5)]
    e = Estimate.from_renders(renders)
    stack = np.stack(renders)
    assert e.n == 5
    np.testing.assert_allclose(e.mean, stack.mean(0))
    np.testing.assert_allclose(e.var, stack.var(0, ddof=1) / 5)
    np.testing.assert_allclose(e.resolution, (np.finfo(np.float32).eps * e.mean) ** 2 / 5)


def test_zero_variance_pixels():
    m = np.full((8, 8, 3), 0.25)
    zero = np.zeros_like(m)
    same = compare(Estimate(m, zero, 16), Estimate(m.astype(np.float32), zero, 16),
                   metrics=False)
    assert same.verdict == "same" and same.p_value == 1.0
    # float32 rounding of an EXR is not a difference; a real one is.
    nudged = m * (1 + 2 * np.finfo(np.float32).eps)
    assert compare(Estimate(m, zero, 16), Estimate(nudged, zero, 16),
                   metrics=False).verdict == "same"
    m2 = m.copy()
    m2[3, 4, 1] = 0.26
    c = compare(Estimate(m2, zero, 16), Estimate(m, zero, 16), metrics=False)
    assert c.verdict == "different" and c.p_value < 1e-20
    assert c.pixel_p[3, 4] < 1e-20 and c.z[3, 4] > 10
    # The floors do not blur neighbours' noise into pixels both renders are sure of.
    v = np.full_like(m, 1e-4)
    v[3, 4] = 0.0
    c = compare(Estimate(m2, v, 16), Estimate(m, v, 16), metrics=False)
    assert c.pixel_p[3, 4] < 1e-20 and c.verdict == "different"
    # Values whose squares underflow float32 carry no variance information: a zero
    # variance there is not certainty (seen in rtref renders: 6e-34 against 3e-32).
    tiny = np.full_like(m, 1e-34)
    assert compare(Estimate(tiny, zero, 16), Estimate(tiny * 50, zero, 16),
                   metrics=False).verdict == "same"
    # Variances declared exact (resolution 0): a zero variance is certainty.
    c = compare(Estimate(m2, zero, 16, resolution=0), Estimate(m, zero, 16, resolution=0),
                metrics=False)
    assert c.p_value == 0.0 and np.isinf(c.z[3, 4])
    assert compare(Estimate(tiny, zero, 16, 0.0), Estimate(tiny * 50, zero, 16, 0.0),
                   metrics=False).verdict == "different"
    # Two closed forms (n = inf) with no uncertainty are exact: p = 0 for a difference.
    c = compare(Estimate(m2, zero, np.inf), Estimate(m, zero, np.inf), metrics=False)
    assert c.p_value == 0.0 and np.isinf(c.z[3, 4]) and c.z[3, 4] > 0
    assert c.to_dict()["exact_pixels_differing"] == 1


def test_a_single_channel_difference_is_found():
    a, b = gaussian_estimate(1, sd=0.1), gaussian_estimate(2, sd=0.1)
    a.mean[10, 10, 2] += 1.0  # t = 28 (15 to 30 dof) in the blue channel only
    c = compare(a, b, metrics=False)
    assert c.verdict == "different"
    assert np.unravel_index(np.argmin(c.pixel_p), c.pixel_p.shape) == (10, 10)
    assert c.z[10, 10] > 9  # the z with the same p as t = 28 at ~30 dof


@pytest.mark.parametrize("bad", ["shape", "nan", "negative", "n"])
def test_bad_estimates_raise(bad):
    m, v = np.ones((4, 4, 3)), np.full((4, 4, 3), 0.01)
    with pytest.raises(ValueError):
        if bad == "shape":
            compare(Estimate(m, v, 8), Estimate(np.ones((4, 5, 3)), np.ones((4, 5, 3)), 8))
        elif bad == "nan":
            Estimate(np.where(m > 0, np.nan, 0), v, 8)
        elif bad == "negative":
            Estimate(m, -v, 8)
        else:
            Estimate(m, v, 1)


def test_closed_form_reference_gets_no_cross_floor():
    # A closed form (n = inf, variance = its uncertainty, here 0) is not a Monte Carlo
    # estimate: the test's own variance alone decides, a plain one-sample t test.
    a = gaussian_estimate(4, n=12)
    a.bound = 0.0  # float64 samples: no float32 rounding (the test is exactly Welch's)
    exact = Estimate(np.ones((32, 32, 3)), np.zeros((32, 32, 3)), np.inf, bound=0)
    c = compare(a, exact, metrics=False, local=0)
    want = 2 * sps.t.sf(np.abs(a.mean - 1) / np.sqrt(a.var), 11)
    np.testing.assert_allclose(c.channel_p, want, rtol=1e-10)


def test_tile_sizes_double_up_to_the_whole_image():
    assert tile_sizes((192, 256), 8) == [8, 16, 32, 64, 128, 256]
    assert tile_sizes((24, 32), 8) == [8, 16, 32]
    assert tile_sizes((4, 4), 8) == [4]


def test_welch_z_test_for_infinite_n():
    p, z = welch(np.array([1.96]), np.array([0.5]), np.array([0.5]), np.inf, np.inf)
    assert p[0] == pytest.approx(0.05, rel=1e-3) and z[0] == pytest.approx(1.96)


# ---- Noiseless pixels: float32 rounding is a bound, not noise ----


def constant_renders(value, N: int = 16, shape=(32, 32), jitter: float = 0.0,
                     seed: int = 0) -> list[np.ndarray]:
    """``N`` renders of a constant (a sky colour); with ``jitter``, float64 noise of
    that standard deviation (a tiny variance)."""
    rng = np.random.default_rng(seed)
    return [np.float64(value) + jitter * rng.standard_normal((*shape, 3))
            for _ in range(N)]


def test_a_constant_two_ulps_apart_is_the_same_and_1e_4_apart_is_different():
    # Two renderers' sky colour: every replica the same value (or jittered by 1e-6 of a
    # float32 ulp: a tiny variance), the two means 2 float32 ulps apart. The old model
    # gave this rounding a variance (eps m)^2 / N that averages away: z = 3.5 per pixel,
    # p = 0 over a tile. Deterministic (fixed seeds); what would fail it: a rounding
    # bound below 2 ulps, or rounding treated as noise again.
    a = np.float32(0.2)
    b = np.nextafter(np.nextafter(a, np.float32(1)), np.float32(1))  # 2 ulps above
    ulp = float(b - a) / 2
    for jitter in (0.0, 1e-6 * ulp):
        ea = Estimate.from_renders(constant_renders(a, jitter=jitter), samples=64)
        eb = Estimate.from_renders(constant_renders(b, jitter=jitter, seed=1), samples=64)
        c = compare(ea, eb, metrics=False)
        assert c.verdict == "same" and c.p_value == 1.0, (jitter, c.family_p)
        # ... and 1e-4 of the value is a real difference (the bound is 2 x 68 u = 8e-6
        # relative), found with p = 0: what would fail it is a bound grown past 1e-4.
        far = Estimate.from_renders(constant_renders(float(a) * (1 + 1e-4), jitter=jitter,
                                                     seed=1), samples=64)
        c = compare(ea, far, metrics=False)
        assert c.verdict == "different" and c.family_p["pixels"] < 1e-20, c.family_p
    # A film's estimate (variance 0 from the film, n = spp) behaves the same.
    zero = np.zeros((32, 32, 3))
    fa, fb = Estimate(np.full_like(zero, a), zero, 64), Estimate(np.full_like(zero, b), zero, 64)
    assert compare(fa, fb, metrics=False).verdict == "same"
    f_far = Estimate(np.full_like(zero, float(a) * (1 + 1e-4)), zero, 64)
    assert compare(fa, f_far, metrics=False).verdict == "different"


def test_rounding_bound_scales_with_the_float32_sum():
    # Higham's bound for n float32 terms plus 4 roundings, relative to the value; a
    # closed form (n = inf) gets the 4 roundings alone (EXR storage, conversions).
    m = np.full((2, 2, 3), 0.5)
    u = 2.0**-24
    np.testing.assert_allclose(Estimate(m, 0 * m, 256).bound, 260 * u * 0.5)
    np.testing.assert_allclose(Estimate(m, 0 * m, np.inf).bound, 4 * u * 0.5)
    e = Estimate.from_renders([m, -m, m], samples=16)  # the mean |x|, not |mean x|
    np.testing.assert_allclose(e.bound, 20 * u * 0.5)
    assert Estimate(m, 0 * m, 16, bound=0).bound.max() == 0.0


# ---- Allowances: a documented approximation bounds a bias, it is not noise ----


@pytest.mark.parametrize("sd, family", [(0.05, "pixels"), (4.0, "tiles 64")])
def test_an_allowance_explains_a_bias_within_it_and_no_more(sd, family):
    # A closed form with an allowance b = 1 % (relative); renders biased by 0.8 b and
    # 1.5 b everywhere, with per-pixel noise (sd of the mean) 0.05 b (the pixel tests
    # decide; with the film's float32 resolution, 1.8e-4 at n = 16, 0.053 b) or 4 b (only
    # the whole image resolves b: sd 4 b / 64). The old model put b into the
    # reference's variance, where it averages away over a tile: 0.8 b gave z ~ 50 over
    # the image (12 with the 4 b noise). False-positive consideration: under 0.8 b the
    # shrunk difference needs noise beyond 0.2 b (3.8 and 3.2 standard errors) on top
    # of the critical value, so "same" fails with probability far below alpha; 1.5 b
    # leaves 0.5 b (9.4 and 8 standard errors), missed with negligible probability.
    # Seeds are fixed.
    from rtref.validation.references import reference_estimate

    b = 1e-2
    exact = np.ones((64, 64, 3))
    ref = reference_estimate(exact, np.zeros_like(exact), allowance=b)
    within = gaussian_estimate(3, (64, 64), 16, 1 + 0.8 * b, sd=4 * sd * b)
    beyond = gaussian_estimate(3, (64, 64), 16, 1 + 1.5 * b, sd=4 * sd * b)
    c = compare(within, ref, metrics=False)
    assert c.verdict == "same", c.family_p
    c = compare(beyond, ref, metrics=False)
    assert c.verdict == "different" and c.family_p[family] < 1e-6, c.family_p
    below = gaussian_estimate(4, (64, 64), 16, 1 - 1.5 * b, sd=4 * sd * b)
    assert compare(below, ref, metrics=False).verdict == "different"  # either sign


def test_an_allowance_holds_per_tile_not_divided_by_its_pixels():
    # One 8 x 8 tile biased by 1.5 b (or 0.8 b), pixel noise 0.5 b: one pixel shows at
    # most (1.5 - 1) / 0.5 = 1 standard error, the tile's mean 0.5 b / (0.5 b / 8) = 8.
    # False-positive consideration as above (0.8 b: 2.4 standard errors of margin
    # beyond the critical value; fixed seeds).
    from rtref.validation.references import reference_estimate

    b = 1e-3
    exact = np.full((64, 64, 3), 0.5)
    ref = reference_estimate(exact, np.zeros_like(exact), allowance=b)
    for bias, verdict in ((0.8, "same"), (1.5, "different")):
        mean = exact.copy()
        mean[16:24, 40:48] *= 1 + bias * b
        test = gaussian_estimate(5, (64, 64), 16, mean, sd=4 * 0.5 * b * 0.5)
        c = compare(test, ref, metrics=False)
        assert c.verdict == verdict, (bias, c.family_p)
        if verdict == "different":
            assert c.family_p["tiles 8"] < 1e-6 and c.family_p["pixels"] > 0.01
            assert np.unravel_index(np.argmin(c.block_p), c.block_p.shape) == (2, 5)


@pytest.mark.slow
def test_whitted_glass_furnace_passes_without_an_allowance(tmp_path):
    # Whitted's importance cutoff on the glass furnace loses up to 2e-3 of a pixel
    # (0.85e-3 over the image); the closed form now keeps exactly the branches above the
    # cutoff, so the suite's row passes on the test itself (before: p = 0, made
    # "biased" by an override on the image-mean bias). False-positive consideration: a
    # test at alpha = 0.01 with a fixed seed (false failure <= 1 %, here p = 1: the
    # render is nearly deterministic); it fails if the closed form misses a branch
    # rtref keeps or the other way round, or if the override comes back as the verdict.
    import io

    from rtref.validation import references as refs
    from rtref.validation.context import QUICK, Context
    from rtref.validation.sections.closed_forms import closed_forms

    ctx = Context(QUICK, tmp_path, log=io.StringIO(),
                  selection={"closed_forms": ["furnace-glass"], "integrators": ["whitted"]})
    (v,) = closed_forms(ctx).verdicts
    assert v.status == "pass" and v.p_value > QUICK.alpha, v.to_dict()
    assert not refs.CASES["furnace-glass"].allowance
    # The closed form itself: the furnace's 1 without the cutoff, less with it.
    o, d = refs.camera_rays(45, (0, 0, 0), (0, 0, 0), 8, 6, 2)
    full = refs.whitted_glass_furnace(o, d, (3, 0, 0), 1.0, 1.5, 64)
    old, refs.IMPORTANCE_CUTOFF = refs.IMPORTANCE_CUTOFF, -1.0
    try:
        lossless = refs.whitted_glass_furnace(o, d, (3, 0, 0), 1.0, 1.5, 64)
    finally:
        refs.IMPORTANCE_CUTOFF = old
    np.testing.assert_allclose(lossless, 1.0, atol=1e-12)
    assert 0.997 < full.min() < 1 - 1e-4 and full.max() == 1.0


# ---- Calibration under the null ----


@pytest.mark.statistical
def test_pixel_p_values_are_uniform_under_the_null():
    # 3072 per-channel Welch p-values of normal samples (n = 8 and 20, unequal
    # variances). KS at 0.001: false-failure probability 0.001.
    rng = np.random.default_rng(11)
    xa = rng.normal(1.0, 1.0, size=(32, 32, 3, 8))
    xb = rng.normal(1.0, 3.0, size=(32, 32, 3, 20))
    a = Estimate(xa.mean(-1), xa.var(-1, ddof=1) / 8, 8)
    b = Estimate(xb.mean(-1), xb.var(-1, ddof=1) / 20, 20)
    c = compare(a, b, metrics=False, **NAIVE)
    assert sps.kstest(c.channel_p.ravel(), "uniform").pvalue > 1e-3
    # With the floors the test is conservative: the fraction of p-values below x stays
    # within x's binomial bound for every x (false failure <= 4 * 0.001).
    cf = compare(a, b, metrics=False)
    for x in (0.001, 0.01, 0.05, 0.2):
        low = int(np.sum(cf.channel_p <= x))
        assert low <= binomial_upper(cf.channel_p.size, x, 1e-3), (x, low)


@pytest.mark.statistical
@pytest.mark.parametrize("alpha", [0.05, 0.2])
def test_verdict_false_positive_rate_at_most_alpha(alpha):
    # 200 independent pairs of normal renders; the count of "different" verdicts is
    # at most Binomial(200, alpha)'s 0.999 quantile (false-failure probability 0.001).
    r = rejection_rate(gaussian_estimate, gaussian_estimate, 200, alpha=alpha)
    assert r.rejections <= binomial_upper(200, alpha, 1e-3), r.to_dict()


# ---- The trap: a render that missed a rare path ----


@pytest.mark.statistical
@pytest.mark.parametrize("n_test, n_ref, p", [(16, 4096, 0.05), (16, 1024, 0.01)])
def test_rare_paths_fool_the_naive_test_but_not_the_floored_one(n_test, n_ref, p):
    # Synthetic renders: samples 0.5 + N(0, 0.1^2), plus 20 with probability p. A 16-spp
    # render mostly misses the spikes (mean low, variance near zero). The naive Welch
    # test (each render's own variance) says "different" for most seed pairs; the
    # floored one keeps the false-positive rate at most alpha = 0.01 (the count is
    # within Binomial(200, 0.01)'s 0.999 quantile: false-failure probability 0.001).
    def test_render(s):
        return spike_estimate(s, (32, 32), n_test, p)

    def ref_render(s):
        return spike_estimate(s, (32, 32), n_ref, p)

    naive = rejection_rate(test_render, ref_render, 200, alpha=0.01, **NAIVE)
    floored = rejection_rate(test_render, ref_render, 200, alpha=0.01)
    assert naive.rate >= 0.5, naive.to_dict()
    assert floored.rejections <= binomial_upper(200, 0.01, 1e-3), floored.to_dict()


def test_a_zero_variance_pixel_is_not_trusted_against_a_closed_form():
    # Seen in the suite (mirror-image, 64 spp): every sample of a pixel missed the
    # sliver of lit floor in it, so the render says 0 with variance 0 where the exact
    # pixel mean is 0.0041. A closed form has no samples, so that zero variance is not
    # "both renders are certain": the pixel keeps its neighbours' variance floor. What
    # would fail it: certainty granted against n = inf (z was 3e17). False-positive
    # consideration: the pixel is 0.5 standard errors of its neighbours' noise off, the
    # rest is noise at alpha = 0.01 with a fixed seed (false failure <= 1 %).
    from rtref.validation.references import FLOAT_REL, reference_estimate

    exact = np.full((32, 32, 3), 0.5)
    test = gaussian_estimate(6, (32, 32), 16, exact, sd=0.08)  # sd of the mean 0.02
    test.mean[10, 7], test.var[10, 7] = 0.49, 0.0
    c = compare(test, reference_estimate(exact, FLOAT_REL * exact), metrics=False)
    assert c.verdict == "same" and c.pixel_p[10, 7] > 0.1, c.family_p


def test_spike_estimate_moments():
    # The generator's mean and variance of the mean against their closed forms.
    n, p, spike, sigma = 64, 0.05, 20.0, 0.1
    e = spike_estimate(5, (64, 64), n, p, spike, 0.5, sigma)
    scale = spike * np.array([1.0, 0.9, 0.75])
    per_sample = sigma**2 + scale**2 * p * (1 - p)
    want_mean, want_var = expected_spike_mean(p, spike, 0.5), per_sample / n
    se = np.sqrt(want_var / 4096)  # standard error of the image average
    assert np.all(np.abs(e.mean.mean((0, 1)) - want_mean) < 5 * se)
    assert np.all(np.abs(e.var.mean((0, 1)) / want_var - 1) < 0.05)
    # ... and the sample variance agrees with one computed from explicit samples.
    rng = np.random.default_rng(9)
    x = 0.5 + rng.normal(0, sigma, (4096, n)) + spike * (rng.random((4096, n)) < p)
    assert np.mean(x.var(-1, ddof=1) / n) / want_var[0] == pytest.approx(1, abs=0.05)


# ---- Power: the tiles find what single pixels cannot ----


@pytest.mark.statistical
def test_tiles_find_a_half_percent_smooth_bias_the_pixel_test_misses():
    # Per-pixel noise 2 % of the mean on each side, a smooth bias of 0.5 % (a ramp
    # from 0.25 % to 0.75 % across the image): per pixel that is z ~ 0.18, in the
    # whole 64 x 64 image z ~ 11. Over 20 seed pairs every verdict is "different";
    # the pixel family alone rejects at most 3 times (its rate is <= 0.01:
    # false-failure probability < 0.001).
    ramp = 1.0 + 0.005 * np.linspace(0.5, 1.5, 64)[None, :, None] * np.ones((64, 64, 3))
    found, pixels_alone = 0, 0
    for s in range(20):
        biased = gaussian_estimate(2 * s, (64, 64), 16, ramp, sd=0.08)
        ref = gaussian_estimate(2 * s + 1, (64, 64), 16, 1.0, sd=0.08)
        c = compare(biased, ref, alpha=0.01, metrics=False)
        found += c.verdict == "different"
        pixels_alone += c.family_p["pixels"] <= 0.01
    assert found == 20
    assert pixels_alone <= binomial_upper(20, 0.01, 1e-3)


# ---- Metrics ----


def test_metrics_closed_forms():
    ref = np.full((16, 16, 3), 0.5)
    test = ref * 1.1
    assert metrics.relmse(test, ref) == pytest.approx(0.05**2 / (0.25 + 1e-2))
    assert metrics.smape(test, ref) == pytest.approx(0.05 / (1.05 + 1e-2))
    assert metrics.relmse(ref, ref) == 0 and metrics.smape(ref, ref) == 0
    assert metrics.flip(ref, ref) == pytest.approx(0, abs=1e-6)
    assert metrics.flip(test, ref) > 0.01
    assert metrics.ciede2000(ref, ref) == pytest.approx(0, abs=1e-9)
    # A 10 % brighter mid-grey is about 3 CIEDE2000 units lighter (L* 76.1 -> 79.1).
    assert 1.5 < metrics.ciede2000(test, ref) < 5
    np.testing.assert_allclose(metrics.error_map(test, ref), 0.05**2 / 0.26)


def test_z_map_image():
    img = metrics.z_map_image(np.array([[-10.0, -2.5, 0.0, 2.5, np.inf]]))
    assert img.shape == (1, 5, 3) and img.dtype == np.float32
    np.testing.assert_allclose(img[0, :, 0], [0, 0, 0, 0.5, 1])
    np.testing.assert_allclose(img[0, :, 2], [1, 0.5, 0, 0, 0])
    np.testing.assert_allclose(img[0, :, 1], [0.5, 0, 0, 0, 0.5])


# ---- The trap in a real render ----


@pytest.mark.slow
@pytest.mark.statistical
def test_the_trap_in_a_real_caustic_render():
    # A glass sphere's caustic under an area light, path traced: a 16-spp render mostly
    # misses the caustic paths in a pixel, the 1024-spp reference finds them. The naive
    # Welch test calls every pair "different"; the floored one none of 5 pairs at
    # alpha = 0.001 (false-failure probability <= 1 - 0.999^5 = 0.5 %).
    import rtref
    from rtref.validation.rejection import render_estimate

    scene = rtref.load(Path(__file__).parent.parent / "scenes" / "glass-under-area-light.xml")
    opts = {"width": 64, "height": 48, "integrator": "path"}
    naive = floored = 0
    for s in range(5):
        test = render_estimate(scene, 2 * s, spp=16, **opts)
        ref = render_estimate(scene, 2 * s + 1, spp=1024, **opts)
        naive += compare(test, ref, 0.001, metrics=False, **NAIVE).verdict == "different"
        floored += compare(test, ref, 0.001, metrics=False).verdict == "different"
    assert naive >= 4
    assert floored == 0


def test_stated_power_is_the_shift_found_four_times_in_five():
    """compare's power (the image-wide relative error its whole-image family alone
    finds with probability 80 %) checked by injection: synthetic renders of 32 x 24
    pixels, noise of known variance with 15-dof variance estimates, against an exact
    reference. The verdict finds the stated shift at least 4 times in 5 (its tile
    families see it too: measured 99.5 % of draws, and 81 % at 3/4 of the shift), and
    half of it in far fewer (33 %), so the figure is a bound, and not a loose one. 200
    draws: binomial standard deviation at most 3.5 %; an overstated power (the bound
    violated) would fall below 75 %."""
    rng = np.random.default_rng(11)
    H, W, n = 24, 32, 16
    exact = np.full((H, W, 3), 0.5) * np.array([1.0, 0.8, 0.6])
    var = (0.2 * exact) ** 2 / n
    ref = Estimate(exact, np.zeros_like(exact), math.inf)

    def draw(shift):
        mean = exact * (1 + shift) + rng.standard_normal(exact.shape) * np.sqrt(var)
        v = var * rng.chisquare(n - 1, exact.shape) / (n - 1)
        return Estimate(mean, v, n)

    power = compare(draw(0.0), ref, metrics=False).power["image"]
    assert 0.0 < power < 0.05
    found = {s: np.mean([compare(draw(s * power), ref, metrics=False).verdict == "different"
                         for _ in range(200)]) for s in (1.0, 0.5)}
    assert found[1.0] >= 0.75, found
    assert found[0.5] <= 0.5, found


@pytest.mark.parametrize("bound", [0.0, 0.01])
def test_stated_power_is_the_whole_image_familys(bound):
    """The power figure recomputed from its definition: the whole image's mean
    difference has variance sum(var) / N^2 and N (n - 1) Satterthwaite dof (equal
    pixels); its family's level is Sidak over 3 channels of alpha / F (F families:
    pixels and each tile size); the shift found with probability 0.8 is the
    noncentral t's, plus the mean error bound the difference uses up first (here a
    declared 1 % of the value). Solved here by bisection on SciPy's noncentral t (16 x
    24 pixels: 5760 dof, below where the power takes the normal limit)."""
    H, W, n = 16, 24, 16
    exact = np.full((H, W, 3), 0.5) * np.array([1.0, 0.8, 0.6])
    var = (0.2 * exact) ** 2 / n
    test = Estimate(exact, var, n, bound=bound * exact)
    ref = Estimate(exact, np.zeros_like(exact), math.inf, bound=0.0)
    got = compare(test, ref, metrics=False).power["image"]
    N = H * W
    F = 1 + len(tile_sizes((H, W, 3), 8))
    level = 1 - (1 - 0.01 / F) ** (1 / 3)
    nu = N * (n - 1)
    crit = sps.t.isf(level / 2, nu)
    lo, hi = 0.0, 50.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if sps.nct.sf(crit, nu, mid) < 0.8 else (lo, mid)
    sd = np.sqrt(var.sum(axis=(0, 1))) / N
    B = test.bound.mean(axis=(0, 1)) + ref.bound.mean(axis=(0, 1))
    expected = np.min((lo * sd + B) / exact.mean(axis=(0, 1)))
    assert got == pytest.approx(expected, rel=1e-6)


def test_a_black_reference_states_no_power():
    zero = np.zeros((8, 8, 3))
    c = compare(Estimate(zero, zero + 1e-4, 16), Estimate(zero, zero + 1e-4, 16),
                metrics=False)
    assert c.power == {"image": None}


def test_z_power_is_found_80_percent_of_the_time():
    # A two-sided z test at level 0.01/3 on the most precise of three channels, shifted
    # alike by the stated relative error: found in 80 % of 20000 draws (+-0.6 %). What
    # would fail it: the level not halved (two-sided), or the least precise channel used.
    rel_se = np.array([0.002, 0.001, 0.004])
    level = 0.01 / 3
    pw = z_power(rel_se, level)
    z = (pw + np.random.default_rng(5).normal(0, rel_se, (20000, 3))) / rel_se
    found = np.any(np.abs(z) > sps.norm.isf(level / 2), axis=1).mean()
    assert 0.79 <= found <= 0.84, found


def test_rate_power_fails_80_percent_of_the_time_at_its_rate():
    # The calibration check's power: at the stated rejection rate the check fails with
    # probability 0.8, at the nominal rate with at most `level`, by enumerating every
    # count with the check's own rule. What would fail it: an off-by-one in the fewest
    # failing count (0.8 becomes about 0.7 or 0.87 at 600 trials).
    for trials, alpha in ((600, 0.01), (1800, 0.1), (40, 0.01)):
        r = rate_power(trials, alpha, 0.01)
        k = np.arange(trials + 1)
        fail = sps.binom.sf(k - 1, trials, alpha) <= 0.01

        def p_fail(rate, k=k, fail=fail, trials=trials):
            return float(np.sum(sps.binom.pmf(k, trials, rate)[fail]))

        assert alpha < r < 1
        assert abs(p_fail(r) - 0.8) < 1e-6, (trials, alpha, p_fail(r))
        assert p_fail(alpha) <= 0.01
