"""The validation suite's section of imported Mitsuba scene files
(:mod:`rtref.validation.sections.imported`).

The section renders each ``scenes/mitsuba/*.xml`` with Mitsuba from the file itself and
with rtref from what its reader made of it. Here, at small budgets: its path verdict
passes on the file as read and fails when rtref renders the file with one BSDF's
reflectance (the file's ``white``) 5 % higher (the reference stays Mitsuba's render of
the original); the photon verdict on a scene with point-light caustics is judged
against the point lights as small spheres, whose renders as jobs of the file are those
of the converted description with its lights replaced (not the file as written, which
has none); the film keeps the file's aspect ratio; a file rtref refuses is listed with
the reader's reason; and a scene loaded before an import that switches NumPy's
printing (colour-science) is still rendered as a job of its file.
"""

from __future__ import annotations

import copy
import io
from dataclasses import replace

import numpy as np
import pytest

from rtref.validation.context import QUICK, Context
from rtref.validation.sections import imported as im

# Small budgets: the path verdicts' renders take a few seconds.
SMALL = replace(QUICK, name="small", width=24, height=24, spp=64, ref_spp=128,
                ref_replicas=8, caustic_replicas=4, biased_replicas=2, photons=5000,
                sppm_passes=4)
GAIN = 1.05  # the injected error: one BSDF's reflectance, in rtref only


def _section(tmp_path, name, integrators, budget=SMALL, change=None, ctx=None):
    ctx = ctx or Context(budget, tmp_path, io.StringIO(),
                         {"imported": [name], "imported_integrators": integrators})
    return ctx, im.imported(ctx, change=change)


def _brighter_white(scene):
    """The scene with the file's ``white`` BSDF (the floor's; the ceiling, the back wall and
    the small cube refer to it too) 5 % more reflective."""
    s = copy.deepcopy(scene)
    white = s.objects[0].surface.color
    users = [o for o in s.objects if o.surface.color == white]
    assert len(users) == 4, len(users)  # the <ref id="white"/>s of cornell.xml
    for o in users:
        o.surface.color = tuple(GAIN * c for c in white)
    return s


def test_path_verdict_passes_on_the_file_and_fails_with_a_changed_reflectance(tmp_path):
    ctx, res = _section(tmp_path, "cornell", ["path"])
    (v,) = res.verdicts
    assert (v.section, v.case, v.integrator) == ("imported", "mitsuba/cornell", "path")
    assert v.status == "pass", (v.p_value, v.measured["relative_bias"])
    assert res.summary["sizes"]["mitsuba/cornell"] == [24, 24]
    # The same Mitsuba reference (cached in ctx), rtref on the changed scene.
    _, bad = _section(tmp_path, "cornell", ["path"], change=_brighter_white, ctx=ctx)
    (w,) = bad.verdicts
    assert w.status == "fail", (w.p_value, w.measured["relative_bias"])
    # Far past the verdict's level (p = 3e-9 at this budget): not a lucky catch.
    assert w.p_value < SMALL.alpha / 100 and w.measured["relative_bias"] > 0, w.p_value


@pytest.mark.slow
def test_photon_on_a_caustic_file_is_judged_against_the_sphere_reference(tmp_path):
    tiny = replace(SMALL, width=16, height=12, spp=16, ref_spp=64, ref_replicas=4)
    ctx, res = _section(tmp_path, "spheres", ["photon"], budget=tiny)
    (v,) = res.verdicts
    assert v.status in ("pass", "biased", "fail"), v.status
    assert v.measured["reference"] == "spheres"
    _, _, region, _, info = ctx.cache[("imported-ref", "mitsuba/spheres")]
    assert region is not None and region.any(), info


def test_a_mitsuba_files_light_spheres_job_renders_the_spheres(tmp_path):
    """The point lights as spheres, rendered as jobs of the file, are the renders of the
    converted description with its lights replaced, bit for bit (the file as written,
    which has point lights, would differ)."""
    from rtref.validation import caustic_refs as cr

    (_, scene), = im.imported_scenes(False, ["spheres"])[0]
    ctx = Context(SMALL, tmp_path, io.StringIO(), {})
    args = (scene, 12, 8, 16, 2, 6)
    jobs = cr.sphere_renders(*args, render=lambda *a: ctx.mitsuba_renders(scene, *a))
    here = cr.sphere_renders(*args)
    for a, b in zip(jobs["renders"], here["renders"], strict=True):
        np.testing.assert_array_equal(np.asarray(a, np.float32), np.asarray(b, np.float32))


def test_render_size_keeps_the_files_aspect_ratio():
    assert im.render_size(32, 32, 32, 24) == (24, 24)
    assert im.render_size(48, 32, 32, 24) == (30, 20)
    assert im.render_size(32, 40, 32, 24) == (16, 20)
    assert im.render_size(32, 40, 64, 48) == (36, 45)
    assert im.render_size(37, 23, 32, 24) == (37, 23)  # no multiple fits: the file's own


def test_every_file_is_picked_up_and_a_refused_one_says_why():
    loaded, skipped = im.imported_scenes(False)
    files = sorted(p.stem for p in im.MITSUBA_SCENES.glob("*.xml"))
    names = sorted(n for n, _ in loaded) + sorted(n for n, _ in skipped)
    assert sorted(names) == sorted(im.PREFIX + f for f in files)
    why = dict(skipped)
    assert "no <sensor>" in why["mitsuba/mesh-materials"]
    quick, _ = im.imported_scenes(True)
    assert [n for n, _ in quick] == [im.PREFIX + q for q in im.QUICK]


def test_a_scene_is_still_its_files_job_after_numpy_prints_legacy():
    from rtref.validation.sources import source_of

    old = np.get_printoptions()
    try:
        np.set_printoptions(legacy=False)
        (_, scene), = im.imported_scenes(False, ["mesh"])[0]  # NumPy scalars in it
        assert source_of(scene) is not None
        np.set_printoptions(legacy="1.13")  # what importing colour-science does
        assert source_of(scene) is not None
    finally:
        np.set_printoptions(**old)


def test_a_textured_files_light_spheres_scene_loads():
    """The light-spheres job loads the converted dict twice (once to measure each
    light's clearance); Mitsuba moves a bitmap's tensor out of the dict it loads, so
    the second load of a textured scene failed ("Bitmap raw tensor has dimension 0")
    unless each load gets its own handles."""
    import warnings

    import rtref
    from rtref.convert import convert
    from rtref.study.execute import _sphere_scene

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = rtref.load(im.MITSUBA_SCENES / "textured-weights.xml")
    tree = convert(scene).to_dict()
    ms, _ = _sphere_scene(tree, 0.05)
    assert any(s.is_emitter() for s in ms.shapes())
