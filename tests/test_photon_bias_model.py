"""The two-term bias model of rtref.validation.bias_model on synthetic renders.

The renders of tests/test_biased_stats.py (correlated noise shared between a seed's
budgets, a reference with its own noise), with a bias of two terms: an edge term
``c_1 n^-beta_1`` on a band of the image (the pixels along a wall's edge) and the
smooth term ``c_2 n^-beta_2`` everywhere (MODELS).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binom

from rtref.validation.bias_model import MODELS, RATES, bias_test, model_weights, power_check
from test_biased_stats import draw, image

ALPHA = 0.01
BUDGETS = (1, 4, 16)


def draw2(rng, L, model, edge=0.05, offset=0.0, R=4, rel_noise=0.02):
    """Paired renders at BUDGETS with the edge term (``edge`` relative at the first
    budget, on columns 8-15: a column of tiles) and the smooth term of ``draw``;
    ``offset``: an error that does not fall with the budget."""
    st, ref = draw(rng, L, model[1], R=R, budgets=BUDGETS, offset=offset,
                   rel_noise=rel_noise)
    band = np.zeros(L.shape[:2])
    band[:, 8:16] = 1.0
    for s, n in zip(st, BUDGETS, strict=True):
        s -= edge * (n / BUDGETS[0]) ** -model[0] * band[..., None] * L
    return st, ref


def test_model_weights_fit_two_terms():
    """Exact on data with both terms; a model of two terms needs three budgets."""
    for model in MODELS.values():
        w_L, w_b = model_weights(BUDGETS, model)
        n = np.asarray(BUDGETS, float)
        I = 2.0 + 0.7 * n ** -model[0] - 0.3 * n ** -model[1]
        assert w_L @ I == pytest.approx(2.0) and w_b @ I == pytest.approx(0.4)
    w_L, _ = model_weights(BUDGETS, MODELS["photon"])
    assert w_L == pytest.approx([1 / 3, -2, 8 / 3])
    with pytest.raises(ValueError, match="budgets"):
        model_weights((1, 4), MODELS["photon"])


def test_an_edge_term_fails_the_one_term_model():
    """A 10 % edge bias on a column of tiles falling as n^-1/2 (photon mapping's,
    measured on a Cornell box), with 1 % noise, is rejected by the one-term model
    (whose limit misses by a third of it), passed by the two-term one: 20 draws.
    What would make it fail: a model without the edge term (the first assertion is
    what the suite's verdict on the Cornell box of meshes was)."""
    rng = np.random.default_rng(7)
    L = image()
    old = new = 0
    for _ in range(20):
        st, ref = draw2(rng, L, MODELS["photon"], edge=0.1, rel_noise=0.01)
        old += not bias_test(st[:2], BUDGETS[:2], RATES["photon"], ref, ALPHA).consistent
        new += not bias_test(st, BUDGETS, MODELS["photon"], ref, ALPHA).consistent
    print(f"rejected: one-term {old}/20, two-term {new}/20")
    assert old >= 15
    assert new <= 2


@pytest.mark.parametrize("integ", ["photon", "sppm"])
def test_two_term_false_positive_rate(integ):
    """Under the two-term model both tests reject at most at alpha: 200 draws, the
    rejection count's binomial tail must not fall below 0.001."""
    rng = np.random.default_rng(12)
    L, N = image(), 200
    k_a = k_b = 0
    for _ in range(N):
        st, ref = draw2(rng, L, MODELS[integ])
        bt = bias_test(st, BUDGETS, MODELS[integ], ref, ALPHA)
        k_a += not bt.consistent
        k_b += not bt.within_bound
    print(f"{integ}: consistency rejects {k_a}/{N}, bound {k_b}/{N}")
    assert binom.sf(k_a - 1, N, ALPHA) > 1e-3
    assert binom.sf(k_b - 1, N, ALPHA) > 1e-3


@pytest.mark.parametrize("integ", ["photon", "sppm"])
def test_two_term_power_by_injection(integ):
    """The stated image power (80 %) of the two-term test holds: that error, constant,
    injected into fresh draws is found in at least 70 % of 100, and the normal model's
    check agrees. What would make it fail: a stated power that ignores the larger
    weights of three budgets' extrapolation."""
    rng = np.random.default_rng(13)
    L = image()
    st, ref = draw2(rng, L, MODELS[integ])
    bt = bias_test(st, BUDGETS, MODELS[integ], ref, ALPHA)
    delta = bt.power["image"]
    hits = 0
    for _ in range(100):
        st_i, ref_i = draw2(rng, L, MODELS[integ], offset=delta)
        hits += not bias_test(st_i, BUDGETS, MODELS[integ], ref_i, ALPHA).consistent
    one = bias_test(st[:2], BUDGETS[:2], RATES[integ], ref, ALPHA).power["image"]
    print(f"{integ}: image power {delta:.4f} (one-term model {one:.4f}), "
          f"found {hits}/100, model {power_check(bt, delta):.2f}")
    assert hits >= 70 and power_check(bt, delta) >= 0.7
