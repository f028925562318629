"""Mitsuba 3 scene files read by rtref (:mod:`rtref.scene.mitsuba_reader`).

The agreement tests render the same file twice, rtref's path tracer on what the reader
made of it and Mitsuba's ``path`` on the original, and compare them with
:func:`rtref.validation.stats.compare` (rtref: the film's variance; Mitsuba: the spread
of 16 renders with different seeds). A wrong camera rotation, field of view,
colour, index of refraction, emitter side or light position fails them (the injected
errors are listed in the report of each change). The error tests check the single
located error that lists every unsupported plugin, and the refusal of outside paths.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import mitsuba_file_estimate
from rtref.scene import SceneError, SceneWarning
from rtref.scene.description import Transform
from rtref.scene.mitsuba_reader import rotation_turns
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare

SCENES = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba"
ALPHA = 1e-3



@pytest.mark.slow
@pytest.mark.parametrize("name", ["cornell", "spheres", "mesh"])
def test_path_agrees_with_mitsuba_on_the_same_file(name):
    path = SCENES / f"{name}.xml"
    scene = rtref.load(path)
    test = render_estimate(scene, seed=1, integrator="path", spp=256)
    ref = mitsuba_file_estimate(path, 32)
    c = compare(test, ref, alpha=ALPHA)
    assert c.verdict == "same", (name, c.p_value, c.metrics)


def test_scene_settings_are_the_files():
    scene = rtref.load(SCENES / "cornell.xml")
    r = scene.render
    assert (r.width, r.height, r.spp, r.max_depth, r.integrator) == (32, 32, 16, 5, "path")
    assert len(scene.objects) == 8 and scene.source == SCENES / "cornell.xml"
    emit = [o for o in scene.objects if o.surface.emission is not None]
    assert len(emit) == 1 and emit[0].surface.emission == (12.0, 11.0, 9.0)


def test_camera_follows_mitsubas_axes_and_fov_axis():
    # Mitsuba's camera looks along its +z with +y up and +x to the left; rtref's along
    # +x with +z up and +y to the left. A camera at (1, 2, 3) looking at the origin
    # with +y up: rtref's forward, left and up axes are the world images of +x, +y, +z.
    xml = """<scene version="3.0.0"><sensor type="perspective">
        <float name="fov" value="30"/><string name="fov_axis" value="y"/>
        <transform name="to_world"><lookat origin="1, 2, 3" target="0, 0, 0" up="0, 1, 0"/>
        </transform><film type="hdrfilm"><integer name="width" value="40"/>
        <integer name="height" value="20"/><rfilter type="box"/></film></sensor>
        <emitter type="constant"/></scene>"""
    cam = rtref.loads(xml).camera
    R = cam.transform.rotation_matrix()
    o = np.array([1.0, 2.0, 3.0])
    forward = -o / np.linalg.norm(o)
    left = np.cross([0.0, 1.0, 0.0], forward)
    left /= np.linalg.norm(left)
    np.testing.assert_allclose(R[:, 0], forward, atol=1e-6)
    np.testing.assert_allclose(R[:, 1], left, atol=1e-6)
    np.testing.assert_allclose(R[:, 2], np.cross(forward, left), atol=1e-6)
    np.testing.assert_allclose(cam.transform.position, o, atol=1e-6)
    # fov_axis y: tan(x/2) = tan(y/2) * W / H.
    expected = 2 * math.degrees(math.atan(math.tan(math.radians(15)) * 40 / 20))
    assert cam.fov == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("fov", ['<float name="fov" value="35"/>',
                                 *(f'<float name="fov" value="35"/><string name="fov_axis" '
                                   f'value="{a}"/>' for a in ("y", "diagonal", "smaller",
                                                             "larger")),
                                 '<string name="focal_length" value="28mm"/>'],
                         ids=["x", "y", "diagonal", "smaller", "larger", "focal_length"])
def test_another_image_shape_keeps_the_files_fov_axis(fov):
    """Rendered at another width and height than the file's 40 x 30, the camera keeps
    the angle of the file's fov_axis, as Mitsuba's sensor does for a film of that size:
    rtref's horizontal angle against Mitsuba's ``x_fov`` at 48 x 32, 30 x 40 and 40 x
    30. Fails where the file's horizontal angle is kept whatever the shape (0.2 - 4
    degrees off for the other axes)."""
    import mitsuba as mi

    xml = """<scene version="3.0.0"><sensor type="perspective">{fov}
        <film type="hdrfilm"><integer name="width" value="{w}"/>
        <integer name="height" value="{h}"/><rfilter type="box"/></film></sensor>
        <emitter type="constant"/></scene>"""
    cam = rtref.loads(xml.format(fov=fov, w=40, h=30)).camera
    for w, h in ((48, 32), (30, 40), (40, 30)):
        sensor = mi.load_string(xml.format(fov=fov, w=w, h=h)).sensors()[0]
        x_fov = float(np.asarray(mi.traverse(sensor)["x_fov"]).ravel()[0])
        assert cam.horizontal_fov(w, h) == pytest.approx(x_fov, abs=1e-4), (w, h)


@pytest.mark.parametrize("turns", [(0.1, 0.2, 0.3), (0.0, 0.25, 0.4), (0.3, -0.25, 0.1),
                                   (-0.45, 0.05, -0.2)])
def test_rotation_decomposition_rebuilds_the_matrix(turns):
    R = Transform(rotate=turns).rotation_matrix()
    np.testing.assert_allclose(Transform(rotate=rotation_turns(R)).rotation_matrix(), R,
                               atol=1e-12)


UNSUPPORTED = """\
<scene version="3.0.0">
    <shape type="ellipsoids"/>
    <shape type="sphere">
        <bsdf type="principled"/>
    </shape>
    <emitter type="projector"/>
    <shape type="sphere"><bsdf type="diffuse">
        <texture type="mesh_attribute" name="reflectance"/></bsdf></shape>
</scene>
"""


def test_one_error_lists_every_unsupported_plugin_with_its_line():
    with pytest.raises(SceneError) as e:
        rtref.loads(UNSUPPORTED, source_name="bad.xml")
    msg = str(e.value)
    for line, tag in [(2, '<shape type="ellipsoids">'), (4, '<bsdf type="principled">'),
                      (6, '<emitter type="projector">'), (8, '<texture type="mesh_attribute">')]:
        assert f"bad.xml:{line}:" in msg and tag in msg, (line, tag, msg)
    assert "(4)" in msg


SENSOR = """<sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
    <integer name="height" value="6"/></film></sensor>"""


def test_values_without_an_equivalent_are_refused_together():
    xml = """<scene version="3.0.0">
        <shape type="sphere"><bsdf type="conductor"><float name="specular_reflectance"
        value="2"/></bsdf></shape>
        <shape type="sphere"><transform name="to_world"><scale x="1" y="2" z="1"/>
        </transform></shape>""" + SENSOR + "</scene>"
    with pytest.raises(SceneError) as e:
        rtref.loads(xml, source_name="v.xml")
    msg = str(e.value)
    assert "v.xml:2:" in msg and "'specular_reflectance': found" in msg
    assert "v.xml:4:" in msg and "(2)" in msg


def test_outside_paths_are_refused_unless_allowed(tmp_path):
    inner = tmp_path / "scene"
    inner.mkdir()
    (tmp_path / "box.obj").write_text((SCENES / "box.obj").read_text())
    xml = textwrap.dedent("""\
        <scene version="3.0.0">
            <shape type="obj"><string name="filename" value="../box.obj"/></shape>
            <emitter type="constant"/>
        """) + SENSOR + "</scene>"
    (inner / "s.xml").write_text(xml)
    with pytest.raises(SceneError, match=r"s\.xml:2:.*'\.\./box\.obj'.*allow_outside_paths"):
        rtref.load(inner / "s.xml")
    scene = rtref.load(inner / "s.xml", allow_outside_paths=True)
    assert scene.objects[0].triangle_count == 12


def test_a_bsdf_outside_twosided_is_one_sided_and_a_gaussian_filter_warns():
    """Mitsuba's opaque BSDFs are black from the back unless in a twosided (rendered
    against Mitsuba in tests/test_mitsuba_wrappers.py, scenes/mitsuba/one-sided.xml);
    a black diffuse is black from both sides."""
    xml = """<scene version="3.0.0"><shape type="rectangle"/>
        <shape type="rectangle"><bsdf type="twosided"><bsdf type="diffuse"/></bsdf></shape>
        <shape type="rectangle"><bsdf type="diffuse"><rgb name="reflectance"
            value="0"/></bsdf></shape>
        <emitter type="constant"/>""" + SENSOR + "</scene>"
    with pytest.warns(SceneWarning) as w:
        scene = rtref.loads(xml, source_name="w.xml")
    assert [o.surface.one_sided for o in scene.objects] == [True, False, False]
    assert "GaussianFilter" in " ".join(str(x.message) for x in w)


def test_a_one_sided_lobe_mixed_with_a_two_sided_one_is_refused():
    """rtref's surface is one-sided or two-sided as a whole."""
    xml = """<scene version="3.0.0"><shape type="sphere"><bsdf type="blendbsdf">
        <float name="weight" value="0.5"/><bsdf type="diffuse"/>
        <bsdf type="twosided"><bsdf type="conductor"/></bsdf></bsdf></shape>
        <emitter type="constant"/>""" + SENSOR + "</scene>"
    with pytest.raises(SceneError, match=r"r.xml:1:.*shaded from the front only mixed"):
        rtref.loads(xml, source_name="r.xml")


def test_a_scene_without_a_sensor_is_refused():
    with pytest.raises(SceneError, match="no <sensor>"):
        rtref.loads('<scene version="3.0.0"><emitter type="constant"/></scene>')


def test_study_plans_a_mitsuba_file_and_renders_the_original_with_mitsuba():
    # The mitsuba: job renders the file itself: the same image as Mitsuba's own load
    # of it with the same seed, which the converted rtref description would not give
    # bit for bit (its rectangles become triangle meshes in another order).
    import mitsuba as mi

    from rtref.study.execute import execute
    from rtref.study.plan import Study, plan

    path = str(SCENES / "spheres.xml")
    p = plan(Study(scenes=[path], integrators=["path", "mitsuba:path"], spp=[4]))
    # (The caustic reference's point lights as spheres render the converted scene.)
    jobs = [j for s in p.scenes for j in s.reference + s.runs
            if j.integrator == "mitsuba:path" and "light_spheres" not in dict(j.options)]
    assert jobs, p
    job = jobs[0]
    result = execute(job)
    assert result.error is None, result.error
    o = dict(job.options)
    ms = mi.load_file(path)
    assert (o["width"], o["height"]) == (48, 32)
    want = np.asarray(mi.render(ms, spp=job.spp, seed=job.seed), np.float32)
    np.testing.assert_array_equal(np.asarray(result.mean), want)


@pytest.mark.parametrize("rfilter", ["", '<rfilter type="gaussian"/>',
                                     '<rfilter type="tent"><float name="radius" value="2"/>'
                                     '</rfilter>'])
def test_mitsubas_render_of_a_file_uses_a_box_filter(tmp_path, rfilter):
    """Mitsuba renders a file for the validation with rtref's box filter (the statistics
    need pixels that share no sample; hdrfilm's default is a Gaussian). What would make
    it fail: the file's filter, or the default one, kept."""
    from rtref.scene.mitsuba_reader import mitsuba_scene

    path = tmp_path / "f.xml"
    path.write_text(f"""<scene version="3.0.0"><shape type="sphere"/>
        <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
        <integer name="height" value="6"/>{rfilter}</film></sensor></scene>""")
    ms, _ = mitsuba_scene(path, "path", 4, 3, 2)
    film = ms.sensors()[0].film()
    assert str(film.rfilter()).startswith("BoxFilter"), film.rfilter()
    assert tuple(film.size()) == (4, 3)
