"""``rtref validate``: a reduced report end to end, and the suite's own arithmetic.

The report runs the closed-form section on a few cases with the path tracer and
Whitted's integrator, and the energy section with the path tracer (``selection``), at
the quick budget; the full suite is ``validation/`` (README there).
"""

import json
import math

import numpy as np
import pytest

from rtref.validation import run as report
from rtref.validation.context import QUICK
from rtref.validation.references import CASES, camera_rays
from rtref.validation.sections.convergence import fit_slope, time_to
from rtref.validation.sections.energy import face_solid_angles

PASSING = ("point-over-plane", "sphere-point-offcentre", "emitting-shell", "furnace-diffuse",
           "mirror-image")


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "r"
    summary = report.run(out, QUICK, sections=["closed_forms", "energy"],
                         selection={"closed_forms": PASSING,
                                    "integrators": ("path", "whitted")})
    return out, summary


def test_report_files(reduced):
    out, summary = reduced
    assert (out / "index.html").is_file() and (out / "summary.json").is_file()
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["counts"] == summary["counts"]
    assert "git_commit" in on_disk["machine"] or "cpu" in on_disk["machine"]
    html = (out / "index.html").read_text()
    for v in summary["verdicts"]:
        assert v["case"] in html
    # Every image the page names exists.
    import re

    for src in re.findall(r"src=['\"](img/[^'\"]+)['\"]", html):
        assert (out / src).is_file(), src


def test_closed_form_verdicts_pass(reduced):
    _, summary = reduced
    cf = [v for v in summary["verdicts"] if v["section"] in ("closed-form", "energy")]
    assert len(cf) >= 12
    bad = [(v["case"], v["integrator"], v["p_value"]) for v in cf if v["status"] != "pass"]
    assert not bad


def test_every_verdict_states_its_power(reduced):
    # The closed forms, the energy balance and the photon bookkeeping each say what they
    # find at 80 %; the page shows it. What would fail it: a verdict built without
    # state_power.
    out, summary = reduced
    for v in summary["verdicts"]:
        pw = v["measured"].get("power_80")
        assert pw and all(x >= 0 for x in pw.values() if isinstance(x, float)), v["claim"]
    assert "detects at 80 %" in (out / "index.html").read_text()


def test_point_light_at_the_sphere_centre_to_float_precision(tmp_path):
    """Whitted at pixel centres against the closed form to float precision. It found the
    inverse-square falloff taken from the shadow ray's offset origin (2^-18 (1 + |p|) off
    the surface: +1.4e-5 in this sphere), now taken from the surface point."""
    s = report.run(tmp_path / "r", QUICK, sections=["closed_forms"],
                   selection={"closed_forms": ("sphere-point-centre",),
                              "integrators": ("whitted",)})
    exact = [v for v in s["verdicts"] if "pixel centres" in v["case"]]
    assert exact and exact[0]["status"] == "pass", exact


def test_failed_run_leaves_no_report(tmp_path, monkeypatch):
    def broken(ctx):
        raise RuntimeError("section failed")

    monkeypatch.setattr(report, "SECTIONS", [("broken", broken)])
    with pytest.raises(RuntimeError):
        report.run(tmp_path / "r", QUICK)
    assert list(tmp_path.iterdir()) == []


def test_cube_faces_cover_the_sphere():
    omega = face_solid_angles(16)
    assert 6 * omega.sum() == pytest.approx(4 * math.pi, rel=1e-12)


def test_camera_rays_follow_the_scene_format():
    # Looking along +x; pixel (0, 0) is top-left: +y (left) and +z (up).
    _, d = camera_rays(90, (0, 0, 0), (0, 0, 0), 4, 4, 1)
    assert d[0, 0, 0, 1] > 0 and d[0, 0, 0, 2] > 0 and np.all(d[..., 0] > 0)
    _, d = camera_rays(90, (0, 0, 0), (0, 0, 0.25), 4, 4, 1)  # Rz(1/4): +x -> +y
    assert np.all(d[..., 1] > 0)


def test_slope_and_time_to_target():
    t = np.array([1.0, 4.0, 16.0])
    e = 0.04 / t
    assert fit_slope(t, e) == pytest.approx(-1.0)
    assert time_to(t, e) == (pytest.approx(4.0), "interpolated")
    tt, how = time_to(t, 1.0 / t)
    assert how == "extrapolated" and tt == pytest.approx(100.0)
    assert time_to(t, np.full(3, 0.5))[1].startswith("never")


def test_closed_forms_are_consistent():
    # pbrt's furnace: Kd = 0.5, I = pi at the centre of a unit sphere: L = 1.
    m, _ = CASES["sphere-point-centre"].exact("path", 8, 6)
    assert m == pytest.approx(np.ones_like(m), rel=1e-12)
    m, _ = CASES["emitting-shell"].exact("path", 8, 6)
    assert m[0, 0] == pytest.approx(np.array([0.5, 0.4, 0.7]) / (1 - np.array([0.6, 0.5, 0.3])))


def test_a_second_run_finds_every_render_in_its_job_store(reduced):
    """The suite's renders are jobs: run again into the same folder, the report renders
    nothing and says the same (every verdict, p-value and statistic). Fails if a render
    bypassed the store, or a stored result came back different from the render."""
    out, first = reduced
    assert first["jobs"]["rendered"] > 0
    assert first["jobs"]["stored"] == first["jobs"]["rendered"]
    again = report.run(out, QUICK, sections=["closed_forms", "energy"],
                       selection={"closed_forms": PASSING,
                                  "integrators": ("path", "whitted")})
    assert again["jobs"] == {"rendered": 0, "cluster": "local", "stored": first["jobs"]["stored"]}

    def verdicts(s):
        return [{k: v for k, v in x.items() if k != "measured"} | {
            "measured": {k: v for k, v in x["measured"].items() if "second" not in k}}
            for x in s["verdicts"]]
    assert verdicts(again) == verdicts(first)


def test_a_scene_changed_after_loading_is_not_a_job(tmp_path):
    """A job names its scene by file or text, so a scene changed in memory must not be
    one: its render would be looked up under the file's unchanged image. Fails if the
    fingerprint check were dropped (the brighter scene's render would come back from
    the store as the original's)."""
    from rtref.validation.context import Context
    from rtref.validation.scenes import load_scene
    from rtref.validation.sections.calibration import scaled_lights
    from rtref.validation.sources import source_of

    ctx = Context(QUICK, tmp_path / "out", jobs=tmp_path / "jobs")
    scene = load_scene("4-diffuse")
    assert source_of(scene) is not None
    opts = dict(integrator="whitted", aa="none", width=8, height=6)
    before, _ = ctx.rtref(scene, **opts)
    assert ctx.jobs_run == 1
    for light in scene.lights:  # changed in place, as a careless section might
        light.intensity *= 2
    assert source_of(scene) is None
    after, _ = ctx.rtref(scene, **opts)
    assert ctx.jobs_run == 1 and len(ctx.store.entries()) == 1
    assert np.allclose(after.mean, 2 * before.mean)
    copy = scaled_lights(load_scene("4-diffuse"), 2.0)
    assert source_of(copy) is None
