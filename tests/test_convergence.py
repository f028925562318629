"""The convergence section's helpers: time to a target and the slope test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom

from rtref.validation.metrics import RELMSE_EPS, relmse
from rtref.validation.sections.convergence import relmse_se, slope_test, time_to


def test_time_to_interpolates_a_falling_curve():
    t = np.array([1.0, 4.0, 16.0])
    assert time_to(t, 0.04 / t) == (pytest.approx(4.0), "interpolated")
    # Between the budgets: log-log interpolation.
    tt, how = time_to(t, 0.02 / t)
    assert how == "interpolated" and tt == pytest.approx(2.0)


def test_time_to_a_curve_that_rises_again_is_never():
    # bench-path's photon row (the reference lacked the caustics): below 1 % at the
    # smallest budget, then above for good. It was "reached at the smallest budget".
    t = np.array([0.58, 0.64, 0.90, 1.40])
    e = np.array([0.0080, 0.0123, 0.0131, 0.0151])
    tt, how = time_to(t, e)
    assert math.isinf(tt) and how.startswith("never")


def test_time_to_takes_the_last_crossing():
    t = np.array([1.0, 2.0, 4.0, 8.0])
    e = np.array([0.02, 0.005, 0.02, 0.005])  # dips below, rises, falls below for good
    tt, how = time_to(t, e)
    assert how == "interpolated" and 4.0 < tt < 8.0


def test_time_to_below_everywhere_is_an_upper_bound():
    t = np.array([1.0, 4.0])
    tt, how = time_to(t, np.array([0.005, 0.001]))
    assert tt == 1.0 and how.startswith("at most")


def test_time_to_extrapolates_only_a_falling_curve():
    t = np.array([1.0, 4.0, 16.0])
    tt, how = time_to(t, 1.0 / t)
    assert how == "extrapolated" and tt == pytest.approx(100.0)
    assert time_to(t, np.full(3, 0.5))[1].startswith("never")
    # Falling overall but rising at the end: never.
    assert time_to(t, np.array([1.0, 0.1, 0.2]))[1].startswith("never")


def _relmse_curve(rng, n, bias=0.0, ref_sd=0.0):
    """relMSE and its standard error at each budget for a synthetic unbiased (or
    biased) render of 48 x 64 pixels with per-sample sd 0.5 against a reference."""
    L = 0.2 + rng.random((48, 64, 3))
    ref = L + ref_sd * rng.standard_normal(L.shape)
    floor = float(np.mean(ref_sd**2 / (ref**2 + RELMSE_EPS)))
    e, se = [], []
    for k in n:
        test = L * (1 + bias) + 0.5 * L * rng.standard_normal(L.shape) / np.sqrt(k)
        e.append(relmse(test, ref) - floor)
        se.append(relmse_se(test, ref))
    return np.array(e), np.array(se)


N_SPP = np.array([64.0, 256.0, 1024.0, 4096.0])


def test_slope_test_accepts_one_over_n():
    rng = np.random.default_rng(0)
    e, se = _relmse_curve(rng, N_SPP, ref_sd=0.002)
    assert slope_test(N_SPP, e, se=se)["pass"]
    # The path tracer's relMSE in the full report (cornell-diffuse), residual errors.
    e = np.array([0.007251, 0.001876, 0.0004666, 0.0001169])
    assert slope_test(N_SPP, e)["pass"]


def test_slope_test_rejects_other_rates():
    rng = np.random.default_rng(2)
    # A biased render: the error flattens at its squared bias (1 % here).
    e, se = _relmse_curve(rng, N_SPP, bias=0.01)
    assert not slope_test(N_SPP, e, se=se)["pass"]
    # A noise that falls as n^-0.8.
    e, se = _relmse_curve(rng, N_SPP ** 0.8)
    assert not slope_test(N_SPP, e, se=se)["pass"]
    assert not slope_test(N_SPP[:2], 1 / N_SPP[:2])["pass"]  # residuals need 3 points


def test_slope_test_false_positive_rate():
    """Unbiased synthetic renders (slope -1 exactly, a noisy reference subtracted as
    its floor): rejections at alpha = 0.01 over 1000 draws stay within the binomial
    tail (p > 0.001)."""
    rng = np.random.default_rng(1)
    N = 1000
    k = 0
    for _ in range(N):
        e, se = _relmse_curve(rng, N_SPP, ref_sd=0.002)
        k += not slope_test(N_SPP, e, se=se)["pass"]
    lo, hi = _ci(k, N)
    print(f"slope test: {k}/{N} rejected at alpha 0.01 (95 % CI {lo:.4f} .. {hi:.4f})")
    assert binom.sf(k - 1, N, 0.01) > 1e-3


def _ci(k, n):
    from scipy.stats import beta

    return (beta.ppf(0.025, k, n - k + 1) if k else 0.0,
            beta.ppf(0.975, k + 1, n - k) if k < n else 1.0)


@pytest.mark.slow
def test_section_issues_verdicts(tmp_path, monkeypatch):
    """The section end to end at a tiny budget (16 x 12 px, short sweeps): a verdict
    per integrator, the path tracer's from the slope test and the biased estimators'
    from the consistency test."""
    from rtref.validation.context import Budget, Context
    from rtref.validation.sections import convergence as conv

    monkeypatch.setattr(conv, "sweeps", lambda quick: {
        "path": [16, 64, 256], "photon": [5_000, 20_000], "sppm": [2, 8]})
    monkeypatch.setattr(conv, "photon_bias", lambda ctx: ("", {}))
    ctx = Context(Budget("quick", 16, 12, 16, 5_000, 2, 64, 8, 3), tmp_path,
                  selection={"convergence": ["cornell-diffuse"]})
    r = conv.convergence(ctx)
    got = {v.integrator: v for v in r.verdicts}
    assert set(got) == {"path", "photon", "sppm"}
    assert got["path"].measured["dof"] == math.inf  # weighted: relMSE's own errors
    assert "p_consistency" in got["photon"].measured
    assert all(v.status in ("pass", "fail", "biased") for v in r.verdicts)
    assert "Consistency of photon mapping and SPPM" in r.html
