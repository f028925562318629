"""The biased-estimator verdict on real renders against closed forms (slow: part of the
statistical suite, `pytest validation -m statistical`, not of the unit tests).

Two closed-form scenes of rtref.validation.references: the light's mirror image (a
caustic, ``L S D E``, that only the photon mappers find) and a point light inside a
diffuse sphere (no caustic; most of the light is interreflection, the photon maps'
part). Renders are small (32 x 24, 16 eye rays, 8 seeds) with 200k photons (per pass
for SPPM, 4 passes): at 3 seeds and 20k photons the consistency test detects only
errors of 7 % over the image and 70 % on the best tile, too weak to find the 5 %
caustic gain these tests inject. The errors are injected into the same renders, so
each test compares like with like.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from rtref.validation import references as refs
from rtref.validation.biased import biased_verdict, case_inputs, judge
from rtref.validation.context import Budget, Context

pytestmark = [pytest.mark.slow, pytest.mark.statistical]

BUDGET = Budget("test", 32, 24, 16, 200_000, 4, 64, 4, 8)
CASES = ("mirror-image", "sphere-point-offcentre")


@pytest.fixture(scope="module")
def verdicts(tmp_path_factory):
    """``(case, integrator) -> (verdict, budgets, stacks, reference)``."""
    ctx = Context(BUDGET, tmp_path_factory.mktemp("biased"))
    # Opt-in, to re-judge the same renders after a change to the tests (never to
    # test a changed renderer): RTREF_BIASED_RENDERS=FILE keeps them in FILE.
    keep = os.environ.get("RTREF_BIASED_RENDERS")
    if keep and Path(keep).exists():
        ctx.cache.update(pickle.loads(Path(keep).read_bytes()))
    out = {}
    for name in CASES:
        for integ in ("photon", "sppm"):
            scene, ref, opts = case_inputs(ctx, name, integ)
            v, _ = biased_verdict(ctx, scene, name, integ, ref, opts)
            stacks = [ctx.cache[k] for k in sorted(
                (k for k in ctx.cache if k[0] == "biased-renders" and k[1] == name
                 and dict(k[2])["integrator"] == integ),
                key=lambda k: dict(k[2])["photons" if integ == "photon" else "spp"])]
            out[name, integ] = (v, v.measured["budgets"], stacks, ref)
            print(name, integ, v.status, v.measured["p_consistency"],
                  v.measured["p_bound"], v.measured["bias_at_budget"],
                  v.measured["power_80"], v.measured["bias_bound"])
    if keep:
        Path(keep).write_bytes(pickle.dumps(
            {k: x for k, x in ctx.cache.items() if k[0] == "biased-renders"}))
    return out


@pytest.mark.parametrize("case", [
    (n, i) for n in CASES for i in ("photon", "sppm")],
    ids=lambda c: "-".join(c))
def test_real_renderer_is_consistent(verdicts, case):
    name, integ = case
    v = verdicts[name, integ][0]
    assert v.status in ("pass", "biased"), (v.note, v.measured)


def _caustic(w: int, h: int) -> np.ndarray:
    """The mirror image's light alone: the photon mappers' closed form minus the
    path tracer's (which lacks ``L S D E``)."""
    case = refs.CASES["mirror-image"]
    return case.exact("photon", w, h)[0] - case.exact("path", w, h)[0]


@pytest.mark.parametrize("integ", [
    "photon",
    # SPPM's bias falls as P^-1/3: the extrapolation weighs the renders 2.7 and -1.7,
    # and at 4/16 passes and 8 seeds the test detects 2.8 % over the image and 6.9 %
    # on the median tile (measured), more than this gain (1.7 % of the image).
    pytest.param("sppm", marks=pytest.mark.xfail(strict=True, reason=(
        "too little power at this budget: 4/16 passes, 8 seeds")))])
def test_caustic_gain_fails(verdicts, integ):
    """5 % more caustic at every budget: an error that does not fall."""
    v, budgets, stacks, ref = verdicts["mirror-image", integ]
    gain = 0.05 * _caustic(BUDGET.width, BUDGET.height)
    w, _ = judge("mirror-image", integ, budgets, [s + gain for s in stacks], ref, 0.01)
    assert w.status == "fail", w.measured


@pytest.mark.parametrize("integ", ["photon", "sppm"])
def test_region_gain_fails(verdicts, integ):
    """5 % more light in one quarter of the image (16 x 12 px), at every budget."""
    v, budgets, stacks, ref = verdicts["sphere-point-offcentre", integ]
    region = np.zeros((BUDGET.height, BUDGET.width, 1))
    region[:12, :16] = 1.0
    w, _ = judge("sphere-point-offcentre", integ, budgets,
                 [s * (1 + 0.05 * region) for s in stacks], ref, 0.01)
    assert w.status == "fail", w.measured


@pytest.mark.parametrize("name", CASES)
def test_bias_that_does_not_fall_fails(verdicts, name):
    """The same render at every budget, 5 % off: an estimator that does not converge."""
    v, budgets, stacks, ref = verdicts[name, "photon"]
    off = stacks[0] + 0.05 * ref.mean
    w, _ = judge(name, "photon", budgets, [off, off.copy()], ref, 0.01)
    assert w.status == "fail", w.measured
