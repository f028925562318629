"""The hard-case suite (scenes/hard, rtref.robustness.hard_cases): every case passes in
float32 against float64 and its reference, and the checks themselves can fail."""

from __future__ import annotations

import numpy as np
import pytest

from rtref.robustness import hard_cases as hc


@pytest.fixture(scope="module")
def results():
    return {r["name"]: r for r in hc.run(quick=True)}


def test_every_scene_has_a_case_or_is_a_reference():
    stems = {p.stem for p in hc.HARD_DIR.glob("*.xml")}
    named = {c.name for c in hc.CASES} | {c.same_as for c in hc.CASES if c.same_as}
    assert stems == named
    for p in hc.HARD_DIR.glob("*.xml"):  # each says what it must show
        assert "<!--" in p.read_text()


@pytest.mark.parametrize("case", [c.name for c in hc.CASES])
def test_hard_case_passes(results, case):
    r = results[case]
    assert set(r) == {"name", "verdict", "f32_vs_f64_error", "power_80", "notes"}
    assert r["verdict"] == "pass", r["notes"]


def test_far_sphere_normals():
    """The sphere's hit point from the ray's closest approach (SphereGroup.hit_offset):
    the normal of a unit sphere 10^4 away is exact to float32 rounding at the radius
    (it was 1.5e-4 rad mean, 5.1e-4 max from ray(t) - c), against float64 NumPy for the
    same float32 rays."""
    from rtref.core.backend import Array3f, Float, UInt32, dr
    from rtref.geometry.quadrics import SphereGroup
    from rtref.geometry.ray import Ray

    rng = np.random.default_rng(1)
    D = 1e4
    yz = rng.uniform(-0.9, 0.9, (4000, 2)) / D
    yz = yz[np.hypot(*yz.T) < 0.9 / D]
    d = np.stack([np.ones(len(yz)), yz[:, 0], yz[:, 1]], 1)
    d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
    c = np.array([D, 0.0, 0.0])
    d64 = d.astype(np.float64)  # the same rays, exactly
    a = np.sum(d64 * d64, 1)
    b = d64 @ -c / a
    l_ = -c - b[:, None] * d64
    t = -b - np.sqrt((1 - np.sum(l_ * l_, 1)) / a)
    exact = -c + t[:, None] * d64
    g = SphereGroup(rotation=None, position=Array3f(D, 0, 0), material=None, count=1,
                    radius=Float(1.0))
    ray = Ray(Array3f(0, 0, 0), Array3f(*d.T), Float(np.inf))
    g.prepare([0])
    t_in = g.interval(0, ray).t_in
    rel = g.hit_offset(UInt32(0), Ray(ray.o, ray.d, t_in), Array3f(D, 0, 0), True)
    n = np.stack([np.asarray(v) for v in dr.normalize(rel)], 1).astype(np.float64)
    err = np.linalg.norm(n / np.linalg.norm(n, axis=1, keepdims=True) - exact, axis=1)
    assert err.max() < 16 * 2.0**-24, err.max()  # a few float32 roundings at r = 1


def test_compare_detects_a_wrong_image():
    y, x = np.mgrid[0:20, 0:30]
    ref = np.repeat((0.5 + 0.01 * x + 0.005 * y)[..., None], 3, -1)  # smooth: no edges
    ok = hc.compare(ref * (1 + 1e-7), ref, 3e-5)
    assert ok["ok"] and ok["flips"] == 0
    bad = ref.copy()
    bad[5, 5] *= 1.01  # one wrong pixel that is not on an edge
    assert not hc.compare(bad, ref, 3e-5)["ok"]


def test_z_compare_detects_a_bias():
    rng = np.random.default_rng(0)
    sd = 0.01
    var = np.full((24, 32, 3), sd * sd)
    a = 0.5 + rng.normal(0, sd, var.shape)
    b = 0.5 + rng.normal(0, sd, var.shape)
    assert hc.z_compare(a, var, b, var)["ok"]
    assert not hc.z_compare(a + 0.02, var, b, var)["ok"]  # 0.02 = 8 block sd


def test_z_compare_allows_the_rounding_of_a_noiseless_mean():
    """A noiseless pixel's float32 mean of n samples is off by about sqrt(n) ULPs (the
    film sums them); that is not a bias, a difference 100 times larger is."""
    n = 512
    a = np.full((8, 8, 3), np.float32(0.2))
    mean32 = np.float32(0)
    for _ in range(n):  # sequential float32 sum, as a film accumulates
        mean32 = np.float32(mean32 + np.float32(0.2))
    a[:] = mean32 / np.float32(n)
    ref, zero = np.full_like(a, 0.2, dtype=np.float64), np.zeros_like(a, dtype=np.float64)
    assert abs(float(mean32) / n - 0.2) > 2 * hc.ULP32 * 0.2  # several ULPs off
    assert hc.z_compare(a.astype(np.float64), zero, ref, zero, n)["ok"]
    assert not hc.z_compare(a + 100 * np.sqrt(n) * hc.ULP32 * 0.2, zero, ref, zero, n)["ok"]


def test_compare_states_the_error_it_finds_for_sure():
    # Deterministic: an image-wide relative error just past the stated power fails, one
    # just inside passes. A bright spot is one edge pixel (allowed past the tolerance), a
    # bright line more than allowed. What would fail it: a power taken at the peak (the
    # spot), one that ignores how many edge pixels may flip (the line), or one that
    # forgets the absolute tolerance.
    y, x = np.mgrid[0:20, 0:30]
    for bright in ((10, 27), (slice(None), 25)):
        ref = np.repeat((0.5 + 0.01 * x + 0.005 * y)[..., None], 3, -1)
        ref[:, 25:] = 4.0
        ref[bright] = 8.0
        pw = hc.compare(ref, ref, 3e-5, abs_tol=1e-4)["power"]
        assert not hc.compare(ref * (1 + 1.01 * pw), ref, 3e-5, abs_tol=1e-4)["ok"], bright
        assert hc.compare(ref * (1 + 0.99 * pw), ref, 3e-5, abs_tol=1e-4)["ok"], bright


def test_a_black_reference_has_no_relative_power():
    # No relative error to speak of; None, not inf (which summary.json could not hold
    # as standard JSON).
    black = np.zeros((8, 8, 3))
    assert hc.compare(black, black, 3e-5)["power"] is None
    assert hc.z_compare(black, black, black, black)["power"] is None


def test_z_compare_finds_its_stated_power_80_percent_of_the_time():
    # Statistical: an image-wide shift of the stated size is found in 80 % of draws where
    # one block and channel carries it (fixed seed, 400 draws: +-2 % binomial noise),
    # half of it far less often. What would fail it: a power from the wrong block, or
    # one without the 80 % quantile.
    rng = np.random.default_rng(3)
    sd = np.full((8, 8, 3), 0.02)
    b = np.zeros((8, 8, 3))
    b[:4, :4, 0], b[4:, 4:, 1] = 2.0, 0.5  # one block and channel finds it first
    var = sd * sd
    pw = hc.z_compare(b, var, b, var)["power"]

    def rate(shift):
        return np.mean([not hc.z_compare(b * (1 + shift) + rng.normal(0, sd), var,
                                         b + rng.normal(0, sd), var)["ok"]
                        for _ in range(400)])

    assert 0.78 <= rate(pw) <= 0.9, rate(pw)
    assert rate(pw / 2) < 0.1


def test_table_lists_every_case(results):
    text = hc.table(list(results.values()))
    assert all(name in text for name in results)


@pytest.mark.parametrize("failures", [[], [("generated 3", "nan", "NaN in the image", "")]])
def test_report_section(monkeypatch, tmp_path, results, failures):
    """The validation report's robustness section: a verdict per hard case and one for
    fuzzing, which fails when a fuzzing case did."""
    import io

    from rtref.robustness import fuzz
    from rtref.validation.context import QUICK, Context
    from rtref.validation.sections.robustness import robustness

    monkeypatch.setattr(hc, "run", lambda quick: list(results.values()))
    monkeypatch.setattr(fuzz, "run", lambda *a, **k: {
        "cases": 20, "generated": 10, "mutated": 10, "by_mutation": {"truncate": 1},
        "failures": failures})
    result = robustness(Context(QUICK, tmp_path, log=io.StringIO()))
    assert "far-sphere" in result.html and "mutated 10" in result.html
    fuzzing = result.verdicts[-1]
    assert fuzzing.case == "fuzzing"
    assert fuzzing.status == ("fail" if failures else "pass")
    assert [v.case for v in result.verdicts[:-1]] == list(results)
