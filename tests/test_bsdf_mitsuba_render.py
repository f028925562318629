"""Mitsuba's conductor, plastic and thindielectric read from Mitsuba files: rtref's path
tracer against Mitsuba's on the same file (statistical, as tests/test_mitsuba_reader.py),
the values read from the instantiated objects, the refusals, and the converter's way back
(rtref -> Mitsuba -> rtref gives the same surfaces, and Mitsuba renders the converted
file as it renders the original)."""

from __future__ import annotations

import numpy as np
import pytest

import rtref
from rtref.scene import SceneError
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare
from test_mitsuba_reader import ALPHA, SCENES, mitsuba_estimate

FILES = ["conductor-gold", "plastic", "thindielectric"]
SENSOR = """<sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
    <integer name="height" value="6"/></film></sensor>"""


@pytest.mark.slow
@pytest.mark.parametrize("name", FILES)
def test_path_agrees_with_mitsuba_on_the_same_file(name):
    """Fails if a lobe's value, Fresnel term or a value read from the file is wrong
    (the compare rejects at alpha 1e-3; a gold sphere read as a white mirror, plastic
    without nonlinear, or a thin sheet reflecting R instead of R' are all rejected)."""
    path = SCENES / f"{name}.xml"
    test = render_estimate(rtref.load(path), seed=1, integrator="path", spp=256)
    ref = mitsuba_estimate(path, 32)
    c = compare(test, ref, alpha=ALPHA)
    assert c.verdict == "same", (name, c.p_value, c.metrics)


def test_named_conductors_take_mitsubas_instantiated_values():
    """Gold and copper's eta and k are those the RGB variant's objects hold (no table of
    rtref's), the tint is read, and Mitsuba's 'none' stays rtref's plain mirror."""
    import mitsuba as mi

    scene = rtref.load(SCENES / "conductor-gold.xml")
    gold, copper, mirror = (o.surface for o in scene.objects[1:])
    for s, material in ((gold, "Au"), (copper, "Cu")):
        p = mi.traverse(mi.load_dict({"type": "conductor", "material": material}))
        assert s.kr == 1.0 and s.kd == 0.0
        assert np.allclose(s.conductor.eta, np.asarray(p["eta.value"]).ravel(), rtol=1e-6)
        assert np.allclose(s.conductor.k, np.asarray(p["k.value"]).ravel(), rtol=1e-6)
    assert gold.conductor.specular == (1.0, 1.0, 1.0)
    assert copper.conductor.specular == pytest.approx((0.9, 0.8, 1.0))
    assert mirror.kr == 1.0 and mirror.conductor is None


def test_plastic_and_thin_values_are_the_files():
    s = rtref.load(SCENES / "plastic.xml").objects[2].surface
    assert s.kp == 1.0 and s.kd == 0.0 and s.plastic.nonlinear
    assert s.plastic.eta == pytest.approx(1.9 / 1.000277, rel=1e-6)
    assert s.plastic.specular == pytest.approx((0.8, 0.9, 1.0))
    assert s.plastic.sampling_weight == pytest.approx(0.9 / (0.9 + 1.3 / 3), rel=1e-6)
    pane = rtref.load(SCENES / "thindielectric.xml").objects[2].surface
    assert pane.kh == 1.0 and pane.thin_eta == pytest.approx(1.5 / 1.000277, rel=1e-6)


def test_values_without_an_equivalent_are_refused_together():
    """Textured conductor and plastic values, a tinted thin dielectric, two conductors in
    one blend and a dielectric blended with a thin one: one error, each located."""
    tex = '<texture type="bitmap" name="{}"><string name="filename" ' \
          'value="bitmap-ramp.png"/></texture>'
    xml = f"""<scene version="3.0.0">
        <shape type="sphere"><bsdf type="conductor">{tex.format("specular_reflectance")}
        </bsdf></shape>
        <shape type="sphere"><bsdf type="plastic">{tex.format("diffuse_reflectance")}
        </bsdf></shape>
        <shape type="sphere"><bsdf type="thindielectric"><rgb name="specular_transmittance"
            value="0.5"/></bsdf></shape>
        <shape type="sphere"><bsdf type="blendbsdf"><float name="weight" value="0.5"/>
            <bsdf type="conductor"><string name="material" value="Au"/></bsdf>
            <bsdf type="conductor"><string name="material" value="Cu"/></bsdf></bsdf></shape>
        <shape type="sphere"><bsdf type="blendbsdf"><float name="weight" value="0.5"/>
            <bsdf type="dielectric"/><bsdf type="thindielectric"/></bsdf></shape>
        {SENSOR}</scene>"""
    with pytest.raises(SceneError) as e:
        rtref.loads(xml, base_dir=SCENES, source_name="q.xml")
    msg = str(e.value)
    for line, what in [(2, "'specular_reflectance'"), (4, "'diffuse_reflectance'"),
                       (6, "specular_transmittance"), (8, "two different conductors"),
                       (11, "a dielectric mixed with a thin dielectric")]:
        assert f"q.xml:{line}:" in msg and what in msg, (line, what, msg)
    assert "(5)" in msg


@pytest.mark.parametrize("name", FILES)
def test_converter_writes_them_back(name, tmp_path):
    """rtref -> Mitsuba XML -> rtref: the same surfaces (weights, Fresnel values, plastic
    and thin parameters). Fails if the converter drops a lobe or writes a value wrongly."""
    from rtref.convert import write_mitsuba_xml

    scene = rtref.load(SCENES / f"{name}.xml")
    out = tmp_path / f"{name}.xml"
    write_mitsuba_xml(scene, out)
    back = rtref.load(out)
    for a, b in zip(scene.objects, back.objects, strict=True):
        for key in ("kd", "kr", "kt", "kp", "kh", "color", "conductor", "plastic"):
            assert getattr(a.surface, key) == getattr(b.surface, key), (key, a, b)
        assert a.surface.thin_eta == pytest.approx(b.surface.thin_eta, rel=1e-6)


@pytest.mark.slow
def test_mitsuba_renders_the_converted_plastic_as_the_original(tmp_path):
    """Mitsuba on the converted file against Mitsuba on the original (two-sided plastic on
    closed spheres renders as the one-sided original)."""
    from rtref.convert import write_mitsuba_xml

    path = SCENES / "plastic.xml"
    out = tmp_path / "plastic.xml"
    write_mitsuba_xml(rtref.load(path), out, spp=32)
    c = compare(mitsuba_estimate(out, 32), mitsuba_estimate(path, 32), alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)
