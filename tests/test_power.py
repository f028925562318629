"""The calibration at scale (rtref.validation.sections.calibration): Mitsuba's render-test rule as
Mitsuba states it, and the section's renders end to end on a tiny budget."""

import io

import numpy as np
import pytest

from rtref.validation.sections import calibration as power
from rtref.validation.stats import Estimate


def _pair(failing: int, z: float = 10.0, side: int = 100):
    """A grey reference whose per-sample variance is 1 in every XYZ channel (16
    samples behind the test) and a test equal to it except ``failing`` pixels, each of
    whose X, Y and Z is ``z`` standard deviations off."""
    import colour

    to_xyz = colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ
    ones = np.linalg.solve(to_xyz, np.ones(3))  # the RGB whose XYZ is (1, 1, 1)
    ref = Estimate(np.full((side, side, 3), 0.5), np.broadcast_to(ones / 256,
                                                                  (side, side, 3)), 256)
    mean = ref.mean.copy()
    mean.reshape(-1, 3)[:failing] += ones * z / 4.0  # sd of the mean: 1 / 4
    return Estimate(mean, np.full_like(mean, 1.0 / 16), 16), ref


def test_mitsuba_rule_passes_at_99_75_percent_of_the_pixel_channels():
    """100 x 100 pixels: 30000 channels, of which 0.25 % (75) may fail: 25 shifted
    pixels (75 channels) pass, 26 fail."""
    different, share = power.mitsuba_rule(*_pair(25))
    assert not different and share == pytest.approx(0.9975, abs=1e-4)
    assert power.mitsuba_rule(*_pair(26))[0]


def test_mitsuba_rule_tests_at_sidaks_level_for_the_pixel_count():
    """z = 5: beyond the critical z for 10^4 pixels (4.89) and within that for 3 x 10^4
    (5.12, a level over the channels) or for alpha itself: 26 such pixels fail only at
    the pixel count's level."""
    assert power.mitsuba_rule(*_pair(26, z=5.0))[0]
    assert not power.mitsuba_rule(*_pair(26, z=4.7))[0]


def test_mitsuba_rule_uses_the_references_variance_with_its_floor():
    """The test's own variance plays no part; the reference's per-sample variance is
    at least 1e-4 (a shift of 4 standard deviations of that floor passes Sidak's level
    for 10^4 pixels, 8 fails)."""
    side = 100
    ref = Estimate(np.full((side, side, 3), 0.5), np.zeros((side, side, 3)), 256)
    for shift, fails in ((4.0, False), (8.0, True)):
        mean = ref.mean + shift * np.sqrt(1e-4 / 16)
        test = Estimate(mean, np.full_like(mean, 1e3), 16)
        assert power.mitsuba_rule(test, ref)[0] is fails


def test_scaled_lights_scales_point_lights_and_emitters():
    from rtref.validation.scenes import load_scene

    for name, attr in (("11-cornell-point", "lights"), ("cornell-diffuse", "objects")):
        scene = load_scene(name)
        brighter = power.scaled_lights(scene, 1.5)
        if attr == "lights":
            assert brighter.lights[0].intensity == pytest.approx(1.5 * scene.lights[0].intensity)
        else:
            e = [o.surface.emission for o in scene.objects if o.surface.emission]
            f = [o.surface.emission for o in brighter.objects if o.surface.emission]
            assert e and np.allclose(np.array(f), 1.5 * np.array(e))


def test_the_section_runs_and_finds_a_large_change(monkeypatch, tmp_path):
    """Tiny budget: 6 seed pairs, 2 trials per change; +50 % light is found by both
    rules in every trial, and rtref's test calls no trial of the same scene different
    (fixed seeds; Mitsuba's rule rejects those on this scene at 16 spp)."""
    from rtref.validation.context import QUICK, Context

    monkeypatch.setattr(power, "SCENES", ("cornell-diffuse",))
    monkeypatch.setattr(power, "PAIRS", {"quick": 6, "full": 6})
    monkeypatch.setattr(power, "TRIALS", {"quick": 2, "full": 2})
    monkeypatch.setattr(power, "LIGHT_CHANGES", (0.0, 0.5))
    monkeypatch.setattr(power, "W", 16)
    monkeypatch.setattr(power, "H", 12)
    monkeypatch.setattr(power, "POWER_SIZE", (32, 24))
    ctx = Context(QUICK, tmp_path, log=io.StringIO())
    verdicts, summary, body = power.false_positives(ctx)
    assert [v.status for v in verdicts] == ["pass", "pass"]
    assert summary["pooled"]["0.01"]["trials"] == 6 and "Clopper-Pearson" in body
    curves, body = power.power_curves(ctx)
    assert curves["cornell-diffuse"]["0.5"] == {"trials": 2, "rtref": 1.0,
                                               "mitsuba_rule": 1.0}
    assert curves["cornell-diffuse"]["0.0"]["rtref"] == 0.0
