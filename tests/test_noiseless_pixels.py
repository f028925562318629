"""A constant sky rendered by rtref and by Mitsuba 3 is the same image.

Over a constant background every render of both renderers returns the same float32
value in every replica, and the two renderers round it differently (measured: rtref's
film and Mitsuba's differ by 10 float32 ulps of 0.2 at 64 spp, Mitsuba drifts by up to
2.3e2 ``u`` at 1024 spp). Before the rounding bound of :mod:`rtref.validation.stats`,
that fixed difference met a variance of about one ulp over ``sqrt(N)`` and the tile
tests reached p = 0: the matrix's verdicts of 8-texture, 9-bumpmap, csg-box, 2-mirror
and default were decided over their backgrounds.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

import rtref
from rtref.rendering.render import render_result
from rtref.validation.context import QUICK, Context
from rtref.validation.stats import Estimate, compare

# A constant sky (the 8-texture scene's), one diffuse sphere lit by a point light.
SKY = (0.2, 0.2, 0.25)
XML = f"""<?xml version="1.0"?>
<scene>
  <camera fov="40"/>
  <light int="20"><position x="0" y="3" z="4"/></light>
  <background><color r="{SKY[0]}" g="{SKY[1]}" b="{SKY[2]}"/></background>
  <sphere radius="1"><surface><color r="0.7" g="0.5" b="0.3"/></surface>
    <position x="5" y="0" z="0"/></sphere>
</scene>
"""
W, H, SPP, SEEDS = 32, 24, 64, 4
REF_SPP, REF_REPLICAS, MAX_DEPTH = 256, 8, 8
ALPHA = 1e-3


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    scene = rtref.loads(XML)
    reps = [np.asarray(render_result(scene, integrator="path", aa="stochastic", spp=SPP,
                                     width=W, height=H, max_depth=MAX_DEPTH,
                                     seed=s).film.image, dtype=np.float64)
            for s in range(SEEDS)]
    # Mitsuba's reference exactly as the matrix renders it (Context.mitsuba: box filter,
    # REF_REPLICAS independent renders, Estimate.from_renders with its default bound).
    ctx = Context(QUICK, tmp_path_factory.mktemp("noiseless"), log=io.StringIO())
    ref = ctx.mitsuba(scene, "noiseless-sky", W, H, REF_SPP, REF_REPLICAS, MAX_DEPTH)
    assert ref is not None, ctx.cache.get("noiseless-sky:why")
    return reps, ref


@pytest.mark.slow
@pytest.mark.statistical
def test_constant_sky_rtref_and_mitsuba_are_the_same(renders):
    # False-positive consideration: over the sky both sides are deterministic, so the
    # verdict there is not random; on the sphere it is a test at ALPHA = 1e-3 with fixed
    # seeds (a correct renderer fails it with probability <= 1e-3). It fails if float32
    # rounding is treated as noise again (p was 1e-228 for this scene), or if the bound
    # is below the renderers' rounding difference.
    reps, ref = renders
    sky = (ref.var.max(axis=-1) == 0) & (np.stack(reps).std(axis=0).max(axis=-1) == 0)
    test = Estimate.from_renders(reps, samples=SPP)
    d = (test.mean - ref.mean)[sky]
    assert sky.sum() > 200  # most of the image is the sky ...
    assert np.any(d != 0)  # ... where the renderers round differently
    assert np.max(np.abs(d) / ref.mean[sky]) < 1e-5  # by a few ulps, not more
    c = compare(test, ref, alpha=ALPHA, metrics=False)
    assert c.verdict == "same", c.family_p
    # One render's film estimate (n = spp) too, as the matrix compares rtref's path.
    film = render_result(rtref.loads(XML), integrator="path", aa="stochastic", spp=SPP,
                         width=W, height=H, max_depth=MAX_DEPTH, seed=7).film
    one = Estimate(np.asarray(film.image, np.float64), np.asarray(film.variance, np.float64),
                   SPP)
    assert compare(one, ref, alpha=ALPHA, metrics=False).verdict == "same"


@pytest.mark.slow
def test_a_sky_1e_4_brighter_is_different(renders):
    # The power the bound leaves over the sky: 1e-4 of the value is beyond both sides'
    # bounds ((64 + 4) u and (1024 + 4) u: 6.5e-5 together), so it is a difference.
    # What would fail it: a bound loose enough to hide 1e-4 of a constant.
    reps, ref = renders
    sky = (ref.var.max(axis=-1) == 0)[..., None]
    brighter = [np.where(sky, r * (1 + 1e-4), r) for r in reps]
    c = compare(Estimate.from_renders(brighter, samples=SPP), ref, alpha=ALPHA,
                metrics=False)
    assert c.verdict == "different", c.family_p


def test_a_glossy_lobes_far_tail_does_not_decide():
    # 3-highlight's sphere is orange (blue 0): its blue channel is the Phong lobe alone,
    # down to 1e-20 of the pixel near the rim. There the variance of the mean, ~1e-44,
    # is below float32's range and stored as 0, while renders at two seeds differ by a
    # few per cent. Two renders by one integrator at two seeds are one estimator: the
    # verdict is "same" unless the test errs (probability <= ALPHA; fixed seeds). What
    # would fail it: a resolution that lets a variance of 0 there stand for certainty
    # (as `tiny32 / (n - 1)` did: p = 0).
    scene = rtref.load("scenes/3-highlight.xml")

    def estimate(seed):
        film = render_result(scene, integrator="path", subset="whitted", spp=1024,
                             width=48, height=36, seed=seed).film
        return Estimate(film.image, film.variance, film.spp, dof=film.variance_dof)

    a, b = estimate(1), estimate(2)
    tail = (b.mean[..., 2] > 0) & (b.mean[..., 2] < 1e-18)
    assert tail.sum() >= 10 and np.all(b.var[..., 2][tail] == 0)  # the case guarded
    c = compare(a, b, alpha=ALPHA, metrics=False)
    assert c.verdict == "same", c.family_p
