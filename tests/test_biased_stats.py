"""The biased-estimator tests of rtref.validation.biased on synthetic data (numpy, fast).

The synthetic renders follow the estimators' bias model, ``E[I(n)] = L + c n^-beta``
with a spatial pattern of the bias, and their noise is what the renders show: per
pixel proportional to sqrt(L) (photon counts), spatially correlated (white noise
blurred over a few pixels, as neighbouring pixels share photons), falling as n^-1/2,
and shared between a seed's budgets (a seed's first photons are the same at every
photon count). The reference has its own noise (32 replicas).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter
from scipy.stats import beta as beta_dist

from rtref.validation.bias_model import RATES, bias_test, model_weights, power_check
from rtref.validation.stats import Estimate

ALPHA = 0.01


def image(H=24, W=32):
    y, x = np.mgrid[0:H, 0:W]
    L = 0.2 + 0.8 * np.exp(-((x - 0.6 * W) ** 2 + (y - 0.4 * H) ** 2) / (0.05 * W * W))
    return np.stack([L, 0.8 * L, 0.6 * L], -1)


def draw(rng, L, beta, R=4, budgets=(1, 4), c=0.05, offset=0.0, rel_noise=0.02,
         blur=1.5, ref_rel=0.003, region=None):
    """Paired renders ``[(R, H, W, 3)] * len(budgets)`` and a reference Estimate.

    ``offset``: a relative error that does not fall with the budget (on ``region``, a
    boolean (H, W) mask, or everywhere)."""
    H, W, _ = L.shape
    pattern = np.cos(np.arange(W) / 5.0)[None, :, None]
    where = np.ones((H, W, 1)) if region is None else region[..., None]

    def noise():
        w = gaussian_filter(rng.standard_normal((H, W)), blur) * blur * 2.5
        return 0.3 * rng.standard_normal(L.shape) + w[..., None]

    stacks = [[] for _ in budgets]
    for _ in range(R):
        e = noise()
        for j, n in enumerate(budgets):
            f = n / budgets[0]
            if j:  # the first photons are shared, the rest new: sd falls as f^-1/2
                e = (e * budgets[j - 1] + noise() * np.sqrt(n * n - budgets[j - 1] ** 2)) / n
            mean = L * (1 + c * f**-beta * pattern + offset * where)
            stacks[j].append(mean + rel_noise * np.sqrt(L) * e)
    sd = ref_rel * L
    ref = Estimate(L + sd * rng.standard_normal(L.shape), sd**2, 32)
    return [np.stack(s) for s in stacks], ref


def caustic(H=24, W=32):
    """Weights of a small bright patch (a caustic's light), zero outside it."""
    y, x = np.mgrid[0:H, 0:W]
    w = np.exp(-((x - 0.25 * W) ** 2 + (y - 0.7 * H) ** 2) / (0.01 * W * W))
    return np.where(w > 0.05, w, 0.0)


def rate_ci(k: int, n: int, conf: float = 0.95) -> tuple[float, float]:
    """Clopper-Pearson interval of a binomial rate."""
    a = (1 - conf) / 2
    lo = beta_dist.ppf(a, k, n - k + 1) if k else 0.0
    hi = beta_dist.ppf(1 - a, k + 1, n - k) if k < n else 1.0
    return float(lo), float(hi)


def test_model_weights_are_richardson():
    w_L, w_b = model_weights([1, 4], 1.0)
    assert w_L == pytest.approx([-1 / 3, 4 / 3])
    assert w_b == pytest.approx([4 / 3, -4 / 3])
    # Exact on data that follow the model, for any beta and more budgets.
    n = np.array([1.0, 4.0, 16.0])
    for beta in (1.0, 1 / 3):
        w_L, w_b = model_weights(n, beta)
        I = 2.0 + 0.7 * n**-beta
        assert w_L @ I == pytest.approx(2.0) and w_b @ I == pytest.approx(0.7)


@pytest.mark.parametrize("integ", ["photon", "sppm"])
def test_false_positive_rate(integ):
    """Under the model (a 5 % bias that falls as n^-beta) both tests reject at most at
    alpha: 300 draws, the rejection count's binomial tail must not fall below 0.001
    (a rate above alpha detected at 0.1 %)."""
    from scipy.stats import binom

    rng = np.random.default_rng(11)
    L, N = image(), 300
    k_a = k_b = 0
    for _ in range(N):
        st, ref = draw(rng, L, RATES[integ])
        bt = bias_test(st, [1, 4], RATES[integ], ref, ALPHA, groups={"caustic": caustic()})
        k_a += not bt.consistent
        k_b += not bt.within_bound
    lo, hi = rate_ci(k_a, N)
    print(f"{integ}: consistency rejects {k_a}/{N} ({lo:.4f}, {hi:.4f}); bound {k_b}/{N}")
    assert binom.sf(k_a - 1, N, ALPHA) > 1e-3
    assert binom.sf(k_b - 1, N, ALPHA) > 1e-3


@pytest.mark.parametrize("integ", ["photon", "sppm"])
def test_constant_offset_fails(integ):
    """An error that does not fall with the budget, 5 % on the whole image or on one
    quarter of it, fails the consistency test (the model bias is 5 % at the first
    budget too, so the report's render alone could not tell them apart). The bound
    (b) compares magnitudes, so where the error cancels the model's bias it cannot
    see it: it must fail for the whole image, where they add up somewhere."""
    rng = np.random.default_rng(3)
    L = image()
    quarter = np.zeros(L.shape[:2], bool)
    quarter[:12, :16] = True
    for region in (None, quarter):
        # Noise at which the stated power (80 %) is below half the error.
        st, ref = draw(rng, L, RATES[integ], offset=0.05, region=region, rel_noise=0.01)
        bt = bias_test(st, [1, 4], RATES[integ], ref, ALPHA)
        assert bt.power["image"] < 0.025
        assert not bt.consistent, bt.p_consistency
        assert region is not None or not bt.within_bound, bt.p_bound


def test_reused_render_fails():
    """An estimator whose bias does not fall: the same render at every budget."""
    rng = np.random.default_rng(4)
    st, ref = draw(rng, image(), 1.0, c=0.05)
    bt = bias_test([st[0], st[0].copy()], [1, 4], 1.0, ref, ALPHA)
    assert not bt.consistent


@pytest.mark.parametrize("where", ["image", "tile", "caustic"])
def test_power_by_injection(where):
    """The stated 80 % power holds: a constant error of the stated size, injected
    into fresh draws of the renders (not only the test's own normal model), is found
    in about 80 % of them (at least 70 %: the formula ignores the other tile sizes,
    which can only add detections). ``caustic``: a weighted group, the error on the
    pixels it weighs."""
    rng = np.random.default_rng(5)
    # A group of one statistic has few dof on a small, strongly correlated image (its
    # stated power then varies from draw to draw): the group's case is a larger image.
    shape, blur = ((48, 64), 1.0) if where == "caustic" else ((24, 32), 1.5)
    L, N = image(*shape), 150
    groups = {"caustic": caustic(*shape)}
    st, ref = draw(rng, L, 1.0, blur=blur)
    bt = bias_test(st, [1, 4], 1.0, ref, ALPHA, groups=groups)
    delta = bt.power[where]
    assert 0 < delta < 0.5
    region = groups["caustic"] > 0 if where == "caustic" else None
    if where == "tile":
        # The tile of median power among the smallest, as power_check injects it.
        t, k = bt.power["tile_index"], bt.families[0].size
        nx = -(-L.shape[1] // k)
        region = np.zeros(L.shape[:2], bool)
        region[(t // nx) * k:(t // nx + 1) * k, (t % nx) * k:(t % nx + 1) * k] = True
    hits = 0
    for _ in range(N):
        st_i, ref_i = draw(rng, L, 1.0, offset=delta, region=region, blur=blur)
        hits += not bias_test(st_i, [1, 4], 1.0, ref_i, ALPHA, groups=groups).consistent
    lo, hi = rate_ci(hits, N)
    model = power_check(bt, delta, where)
    print(f"{where}: delta {delta:.4f}: detected {hits}/{N} ({lo:.2f}, {hi:.2f}); "
          f"normal model {model:.2f}")
    assert hi >= 0.7 and model >= 0.7


@pytest.mark.parametrize("integ", ["photon", "sppm"])
def test_a_caustic_group_finds_a_caustic_error(integ):
    """5 % more light on a caustic patch (an eighth of the image) is found by the
    group weighted by the caustic's light wherever the group's stated power is below
    half the error it makes there; the same renders without the error pass. What would
    make it fail: a power that overstates what the group finds, or a group that
    rejects error-free renders (a variance that left out the reference's or the
    pixels' correlation). Weights that are lost (a uniform group: the image again)
    fail test_power_by_injection[caustic] (0 of 150 found)."""
    rng = np.random.default_rng(21)
    L = image(48, 64)
    w = caustic(48, 64)
    C = 1.5 * w[..., None] * L  # the caustic's light, on top of the rest
    shift = 0.05 * np.sum(w[..., None] * C) / np.sum(w[..., None] * (L + C))
    beta = RATES[integ]
    for _ in range(5):
        st, ref = draw(rng, L + C, beta, rel_noise=0.002, blur=1.0, ref_rel=0.001)
        gained = [s + 0.05 * C for s in st]
        bt = bias_test(gained, [1, 4], beta, ref, ALPHA, groups={"caustic": w})
        assert bt.power["caustic"] < shift / 2, (bt.power, shift)
        assert not bt.consistent, bt.p_consistency
        assert bias_test(st, [1, 4], beta, ref, ALPHA, groups={"caustic": w}).consistent


def test_a_group_needs_weights():
    """Weights of the wrong shape, negative or all zero are an error, not a verdict."""
    rng = np.random.default_rng(2)
    st, ref = draw(rng, image(), 1.0)
    for w in (np.ones((3, 3)), -caustic(), np.zeros((24, 32))):
        with pytest.raises(ValueError, match="group"):
            bias_test(st, [1, 4], 1.0, ref, ALPHA, groups={"caustic": w})


def test_sppm_rate_follows_the_integrator():
    """The SPPM bias exponent is 1 - gamma of the integrator's radius reduction."""
    from rtref.integrators.sppm import GAMMA

    assert RATES["sppm"] == pytest.approx(1 - GAMMA)


def test_a_noiseless_sky_is_judged_by_its_rounding():
    """A tile of constant sky, noiseless in every render and in the reference, whose
    values differ by float32 rounding (20 steps: what two renderers' films differ by at
    these budgets) is no evidence of a bias; 3e-4 of the value is (the bound here is
    1.1e-4 of it: 1028 float32 roundings of a render, assumed, times the extrapolation's
    weights 4/3 + 1/3). What would make it fail: an exact-tile rule tighter than the
    renders' rounding (the old 1e-6 relative tolerance failed this sky at p = 0), or a
    bound so loose that it hides 3e-4."""
    rng = np.random.default_rng(11)
    L = image()
    L[:8, :8] = 0.4  # the sky: one 8 x 8 tile
    stacks, ref = draw(rng, L, RATES["photon"])
    for s in stacks:
        s[:, :8, :8] = 0.4  # noiseless in every render
    sky = np.float32(0.4)
    for steps, ok in ((20, True), (None, False)):
        m = ref.mean.copy()
        m[:8, :8] = float(sky + steps * np.spacing(sky)) if steps else 0.4 * (1 + 3e-4)
        v = ref.var.copy()
        v[:8, :8] = 0.0
        r = Estimate(m, v, ref.n)
        t = bias_test(stacks, (1, 4), RATES["photon"], r, ALPHA)
        assert t.consistent == ok, (steps, t.p_consistency)
