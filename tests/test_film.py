"""The film's per-pixel variance of the mean (rtref.rendering.film)."""

import numpy as np
import pytest

from helpers import scene_of
from rtref.core.backend import Color3f, UInt32, dr
from rtref.device.scene import build
from rtref.rendering.driver import CameraSamples
from rtref.rendering.film import render_film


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

    film = render_film(dev, radiance, CameraSamples(dev.camera, "stochastic", 8, 1, 64, 4))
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
    from rtref.device.camera import grid_size

    dev = build(scene_of(), 8, 6)
    g = plots or grid_size(spp, rays)
    films = [render_film(dev, radiance, CameraSamples(dev.camera, aa, g, rays, spp, s))
             for s in range(SEEDS)]
    means = np.array([np.asarray(f.image, np.float64) for f in films])
    reported = np.array([np.asarray(f.variance, np.float64) for f in films])
    return means.var(axis=0, ddof=1).sum() / reported.mean(axis=0).sum(), films[0]


@pytest.mark.parametrize("spp, rays", [(16, 1), (64, 1), (20, 1), (32, 2), (27, 3),
                                       (4, 1)])
def test_stratified_variance_matches_the_seed_to_seed_spread(spp, rays):
    """A ramp across the pixel plus noise: the film's variance of the mean against the
    variance of the means over 48 seeds. 48 pixel means of 48 seeds: the spread's sum
    over 48 pixels of 47-dof estimates has a relative standard deviation of
    sqrt(2 / (47 * 48)) = 3 %; 15 % is 5 of them. The sample variance over all rays
    (what the film reported before) counts the ramp and gives 0.016-0.25 here; pairs of
    neighbouring cells instead of second differences 0.17-0.53. 20 spp: 16 stratified
    rays and 4 uniform ones; 32 and 27 spp with 2 and 3 rays per cell: pairs inside a
    cell (pairs across two cells, as for an odd count before, gave half the ratio at 3
    rays); 4 spp: a 2 x 2 grid, pairs of neighbouring cells, which count the ramp
    between them: 0.17 (the pairs' divisor off by 2 would give 0.09 or 0.35)."""
    ratio, film = _spread_over_reported(_gradient, spp, rays=rays)
    if spp == 4:
        assert 0.12 < ratio < 0.25, ratio
    else:
        assert abs(ratio - 1) < 0.15, ratio
    assert film.dof is not None and film.variance_dof < spp - 1


def test_independent_rays_keep_the_sample_variance():
    """Rays through the pixel centre are independent: the sample variance, n - 1 dof."""
    ratio, film = _spread_over_reported(_gradient, 16, aa="none")
    assert abs(ratio - 1) < 0.15, ratio
    assert film.dof is None and film.variance_dof == 15


@pytest.mark.parametrize("aa, g, rays, spp", [("stochastic", 3, 1, 12), ("stochastic", 4, 1, 19),
                                              ("super", 4, 1, 19), ("super", 5, 1, 57),
                                              ("stochastic", 32, 1, 1030),
                                              ("stochastic", 2, 3, 27), ("stochastic", 2, 1, 9)])
def test_difference_plan_counts_and_dof(aa, g, rays, spp):
    """The plan's count against an enumeration of the rays its kernel mask selects, and
    its dof against the eigenvalues of the quadratic form of those differences (rows of
    unequal length included: the super layouts' last row is partial)."""
    from rtref.rendering.film import Differences

    d = Differences.of(aa, g, rays, spp)
    picked = [j for j in range(d.stratified) if j % d.period >= d.start
              and (not d.odd or (j % d.period) % 2 == 1)]
    assert d.count == len(picked)
    rows = np.zeros((len(picked), d.stratified))
    for i, j in enumerate(picked):
        if d.a:
            rows[i, j - 2:j + 1] = (d.a, d.b, 1.0)
        else:
            rows[i, j - 1:j + 1] = (d.b, 1.0)
    lam = np.linalg.eigvalsh(rows.T @ rows)
    assert d.dof == pytest.approx(lam.sum() ** 2 / (lam**2).sum())
    if rays > 1:  # pairs inside a cell: both rays of a pair in the same cell
        assert all(j // rays == (j - 1) // rays for j in picked)


@pytest.mark.parametrize("aa, plots, spp, plan", [("stochastic", 8, 16, False),
                                                  ("super", 4, 2, False),
                                                  ("stochastic", 1, 2, True)])
def test_layouts_without_differences_keep_the_sample_variance(aa, plots, spp, plan):
    """More cells than rays (no full grid: every ray is uniform over the pixel), or too
    few rays along a row to difference: no plan, the sample variance with spp - 1 dof (a
    plan with no differences divided by zero). One cell of two rays: one pair."""
    from rtref.rendering.film import Differences

    assert (Differences.of(aa, plots, 1, spp) is not None) is plan
    dev = build(scene_of(), 4, 3)
    film = render_film(dev, _gradient, CameraSamples(dev.camera, aa, plots, 1, spp, 0))
    var = np.asarray(film.variance)
    assert np.all(np.isfinite(var)) and np.all(var > 0)
    assert film.variance_dof == (1 if plan else spp - 1)


def test_a_renders_timing_includes_its_preparation(monkeypatch):
    """A photon map is part of a render's cost: the time :meth:`prepare` takes is in the
    film's wall and execution time (equal-time comparisons charge it). Fails if the
    preparation were timed apart or not at all (the film's passes take milliseconds)."""
    import time
    from pathlib import Path

    import rtref
    from rtref.integrators.path import Path as PathIntegrator
    from rtref.rendering.render import render_result

    scene = rtref.load(Path(__file__).parent.parent / "scenes" / "4-diffuse.xml")
    monkeypatch.setattr(PathIntegrator, "prepare", lambda self, dev: time.sleep(0.3))
    t = render_result(scene, integrator="path", spp=1, width=8, height=6).film.timing
    assert t.wall >= 0.3 and t.execute >= 0.3 - t.compile


# ---- Frozen passes ----
def _film(scene_file, integrator, spp, freeze, calls=None, **options):
    """The film of ``scene_file`` rendered through ``render_film`` directly, the
    integrator's estimator counted into ``calls`` each time it is traced."""
    from pathlib import Path

    import rtref
    from rtref.integrators import registry
    from rtref.rendering.options import resolve_options

    scene = rtref.load(Path(__file__).parent.parent / "scenes" / scene_file)
    opts = resolve_options(scene, None, integrator=integrator, spp=spp, width=12, height=9,
                           seed=3, **options)
    dev = build(scene, opts.width, opts.height)
    integ = registry.get(integrator)(opts, None)
    integ.prepare(dev)

    def radiance(*args):
        if calls is not None:
            calls.append(1)
        return integ.sample(*args)

    return render_film(dev, radiance, CameraSamples.of(dev, integ.options, integ.spp),
                       freeze=freeze)


@pytest.mark.parametrize("scene_file, integrator, spp, options", [
    ("bench-path.xml", "path", 9, {}),  # passes of 2, 2, 2, 2, 1 samples
    ("bench-path.xml", "path", 17, {"aa": "stochastic"}),  # 3 x 5, then 2
    ("11-cornell-area.xml", "photon", 11, {"photons": 2000}),  # 2 x 5, then 1
    ("meshes/cornell-mesh.xml", "path", 10, {}),
    ("2-mirror.xml", "whitted", 16, {}),
    # No caustic photon: an empty map, whose arrays as inputs aborted the recording.
    ("3-highlight.xml", "photon", 5, {"photons": 5000}),
])
def test_frozen_passes_render_what_traced_passes_render(scene_file, integrator, spp,
                                                        options):
    """Later passes replay the kernels the first pass of their sample count recorded
    (``dr.freeze``); the image and variance are bit for bit those of passes traced one by
    one. Fails where a value that differs between passes reaches a recording as a
    Python number (it replays with the first pass's value): with the pass's end made
    opaque inside the recording, the last, shorter pass traced the first one's count
    of samples and these images differed in almost every pixel."""
    frozen = _film(scene_file, integrator, spp, True, **options)
    traced = _film(scene_file, integrator, spp, False, **options)
    assert np.any(np.asarray(frozen.image) != 0)
    for a, b in ((frozen.image, traced.image), (frozen.variance, traced.variance)):
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_frozen_passes_trace_the_estimator_once_per_sample_count():
    """A render of 17 samples per pixel in six passes (3 x 5, then 2) traces its
    estimator as often as three passes traced one by one would: the rehearsal, and a
    recording for each sample count; the other four passes replay. Fails where
    freezing is off, or where a per-pass value (the pass's index, its seed) is part of
    what the frozen pass is keyed on, so that every pass records anew."""
    frozen, traced = [], []
    _film("4-diffuse.xml", "path", 17, True, frozen)
    _film("4-diffuse.xml", "path", 17, False, traced)
    per_pass = len(traced) / 7  # a symbolic loop may trace its body twice
    assert len(frozen) == 3 * per_pass


def test_rtref_freeze_0_traces_every_pass(monkeypatch):
    """``RTREF_FREEZE=0`` in the environment (the way out where a recording fails in a
    way Dr.Jit does not refuse): a film asked to freeze traces its estimator as often
    as one that is not, and renders the same image. Fails if the variable is not read,
    or read once at import (a process could not turn it off for its later renders)."""
    frozen, off, traced = [], [], []
    a = _film("4-diffuse.xml", "path", 17, True, frozen)
    monkeypatch.setenv("RTREF_FREEZE", "0")
    b = _film("4-diffuse.xml", "path", 17, True, off)
    monkeypatch.delenv("RTREF_FREEZE")
    _film("4-diffuse.xml", "path", 17, False, traced)
    assert len(off) == len(traced) > len(frozen)
    np.testing.assert_array_equal(np.asarray(a.image), np.asarray(b.image))


def test_a_collection_during_a_recording_does_not_abort():
    """Python's cyclic garbage collector, run inside a recording, freed an earlier
    render's arrays there (a photon map's); Dr.Jit refuses the host callback that
    releases them while it records, and aborted the process. A child process renders
    with photon mapping, then with Whitted in passes, at Python's own collection
    thresholds: the collector's turn came inside the Whitted render's first recording
    in 5 runs of 5. It must finish. Fails (the child aborts, 5 runs of 5) where the
    frozen pass runs with the collector on."""
    import subprocess
    import sys
    from pathlib import Path

    child = r"""
import sys
import rtref
from rtref.rendering.render import render_result
scene = rtref.load(sys.argv[1])
render_result(scene, integrator="photon", photons=5000, spp=2, width=24, height=18)
render_result(scene, integrator="whitted", spp=10, width=24, height=18)
print("finished")
"""
    scene = Path(__file__).parent.parent / "scenes" / "1-transmission.xml"
    out = subprocess.run([sys.executable, "-c", child, str(scene)], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0 and "finished" in out.stdout, out.stderr[-2000:]


def test_a_refused_recording_traces_the_passes_instead():
    """An estimator whose arrays the walk for the recording's inputs cannot reach (one
    bound in a ``functools.partial``) makes Dr.Jit refuse the recording. The film warns
    once and traces its passes, with the image traced passes give. Fails where the
    refusal escapes (the render raises) or the fallback returns another image."""
    import functools

    from rtref.core.backend import Float

    dev = build(scene_of(), 8, 6)
    hidden = Float(0.25, 0.5)

    def glow(values, scene, ray, rng, active):
        return Color3f(dr.gather(Float, values, UInt32(1)) * rng.next_float32())

    radiance = functools.partial(glow, hidden)
    samples = CameraSamples(dev.camera, "stochastic", 4, 1, 16, 1)
    with pytest.warns(RuntimeWarning, match="could not record") as caught:
        frozen = render_film(dev, radiance, samples)
    assert len(caught) == 1
    traced = render_film(dev, radiance, samples, freeze=False)
    assert np.any(np.asarray(frozen.image) != 0)
    assert np.array_equal(np.asarray(frozen.image), np.asarray(traced.image))
    assert np.array_equal(np.asarray(frozen.variance), np.asarray(traced.variance))
