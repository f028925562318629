"""Mitsuba's conductor, plastic and thindielectric read from Mitsuba files: rtref's path
tracer against Mitsuba's on the same file (statistical, as tests/test_mitsuba_reader.py),
the values read from the instantiated objects, the refusals, and the converter's way back
(rtref -> Mitsuba -> rtref gives the same surfaces, and Mitsuba renders the converted
file as it renders the original)."""

from __future__ import annotations

import numpy as np
import pytest

import rtref
from helpers import assert_primal_is_plain
from helpers import mitsuba_file_estimate as mitsuba_estimate
from rtref.scene import SceneError
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare
from test_mitsuba_reader import ALPHA, SCENES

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
        <shape type="sphere"><bsdf type="plastic">{tex.format("specular_reflectance")}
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
    for line, what in [(2, "'specular_reflectance'"), (4, "'specular_reflectance'"),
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


@pytest.mark.slow
@pytest.mark.statistical
def test_photon_caustic_of_a_gold_mirror_is_the_tinted_mirror_image_term():
    """The report's caustic scene (scenes/10-photon-caustic.xml) with its mirror made of
    gold: ``LS+DE`` (photon mapping) on the floor equals the light's mirror image term
    times ``F_c`` at the mirror point, per channel (photons carry the conductor's
    reflectance). Points and tolerance as tests/test_lpe_render.py's mirror test (4 sigma
    of the k-nearest estimate plus its bias). Fails where photons bounce off the
    conductor as off a white mirror (the blue channel three times too bright)."""
    import math

    from tests.helpers import render_np
    from tests.test_lpe_render import LIGHT, MIRROR_Y, caustic_points

    from rtref.scene.mitsuba_materials import Conductor
    from rtref.scene.surface import Surface
    from test_bsdf_mitsuba_lobes import GOLD, np_fresnel_conductor

    scene = rtref.load(SCENES.parent / "10-photon-caustic.xml")
    mirror = next(o for o in scene.objects if o.name == "mirror")
    mirror.surface = Surface(kr=1.0, conductor=Conductor(*GOLD))
    W, H, k, radius = 48, 36, 100, 0.25
    img = render_np(scene, integrator="photon", paths="LS+DE", width=W, height=H, spp=1,
                    aa="none", photons=400_000, k=k, radius=radius, seed=11)
    x, want, chosen = caustic_points(scene, W, H, radius)
    # the conductor's reflectance where the path x -> light's image crosses the mirror
    image = LIGHT + np.array([0, 2 * (MIRROR_Y - LIGHT[1]), 0])
    v = image - x
    cos = np.abs(v[..., 1]) / np.linalg.norm(v, axis=-1)
    F = np_fresnel_conductor(cos.ravel(), *GOLD).reshape(H, W, 3)
    got = np.array([img[iy, ix] for iy, ix in chosen])
    ref = np.array([want[iy, ix] * F[iy, ix] for iy, ix in chosen])
    ratio = got.mean(0) / ref.mean(0)
    sigma = 1 / math.sqrt(k * len(chosen))
    bias = 1 / (k - 1) + 0.005
    assert np.all(np.abs(ratio - 1) <= 4 * sigma + bias), (ratio, sigma, len(chosen))


def _mixed_scene():
    """conductor-gold.xml with its mirror sphere made plastic and a thin sheet added."""
    scene = rtref.load(SCENES / "conductor-gold.xml")
    from rtref.scene.description import Sphere, Transform
    from rtref.scene.mitsuba_materials import Plastic
    from rtref.scene.surface import Surface

    scene.objects[3].surface = Surface(kp=1.0, plastic=Plastic((0.2, 0.6, 0.3)))
    scene.objects.append(Sphere(radius=0.3, transform=Transform((0.0, -0.7, 0.6)),
                                surface=Surface(kh=1.0, thin_eta=1.4)))
    return scene


def test_the_primal_of_a_differentiable_render_is_the_plain_render():
    """With a parameter's gradient on, the render (path replay) gives the plain image:
    the parameters keep the plastic's and the thin sheet's weights (k_d would otherwise
    be recomputed as 1 - k_s - k_r - k_t, adding a diffuse lobe to them)."""
    assert_primal_is_plain(_mixed_scene(), max_depth=5)


def test_forward_gradient_through_the_new_lobes_equals_central_differences():
    """d(mean image)/d(floor colour) in forward mode against central differences (same
    seed), the floor seen through the conductor, the coat and the thin sheet; in value,
    the forward render is the plain image. Fails if applying the parameters changes the
    new lobes' weights, or the replay's paths leave the primal's."""
    from rtref.core.backend import Color3f, dr

    scene = _mixed_scene()
    kw = dict(integrator="path", spp=4, max_depth=4, width=20, height=12, seed=2)
    params = rtref.traverse(scene)
    key = next(k for k in params.keys() if k.endswith("surface.color"))
    base = np.asarray(dr.detach(params[key]), np.float64).ravel()
    plain = np.asarray(rtref.render(scene, **kw), np.float64)
    dr.enable_grad(params[key])
    img = rtref.render(scene, **kw)
    np.testing.assert_allclose(np.asarray(dr.detach(img), np.float64), plain, rtol=1e-4,
                               atol=1e-5)
    dr.set_grad(params[key], Color3f(1.0, 0.0, 0.0))
    dr.forward_to(img)
    g = float(np.asarray(dr.grad(img), np.float64)[..., 0].mean())
    dr.disable_grad(params[key])
    h, out = 0.01, []
    for s in (h, -h):
        params[key] = Color3f(float(base[0] + s), float(base[1]), float(base[2]))
        params.update()
        out.append(float(np.asarray(rtref.render(scene, **kw), np.float64)[..., 0].mean()))
    params[key] = Color3f(*map(float, base))
    params.update()
    assert g == pytest.approx((out[0] - out[1]) / (2 * h), rel=1e-3)



def test_path_replay_gives_the_coat_no_derivative_of_the_dielectric():
    """Path replay's event value (rtref.integrators.prb) on a surface mixing plastic and a
    dielectric: a coat event (u1 in the coat's range, before the dielectric's) carries no
    derivative of k_t, a dielectric event does (k_t F). Fails if the replay takes the
    coat's events for the dielectric's."""
    from tests.helpers import scene_of

    from rtref.core.backend import Array3f, Float, UInt32, dr
    from rtref.device.scene import build
    from rtref.integrators.prb import event_value
    from rtref.materials.bsdf import SurfaceBSDF
    from rtref.scene.description import Sphere, Transform
    from rtref.scene.mitsuba_materials import Plastic
    from rtref.scene.surface import Surface

    surface = Surface(color=(0.5, 0.5, 0.5), kp=0.4, kt=0.4, ior=1.5,
                      plastic=Plastic((0.2, 0.6, 0.3)))
    dev = build(scene_of(Sphere(radius=1, transform=Transform((3, 0, 0)), surface=surface)),
                4, 4)
    bsdf = SurfaceBSDF(dev.effects)
    m = dev.materials.at(UInt32(0), True, dev.effects)
    dr.enable_grad(m.kt)
    n, wi = Array3f(0, 0, 1), Array3f(0.6, 0, 0.8)
    wo = Array3f(-0.6, 0, 0.8)
    w = surface.plastic.sampling_weight
    c_s = 0.2 + 0.4 * (1 - w)  # the smooth lobes' share
    for u1, derivative in ((c_s + 0.2 * w, False), (0.95, True)):
        v = event_value(bsdf, m, n, wi, wo, Float(u1), dr.full(dr.mask_t(Float), True, 1),
                        dr.full(dr.mask_t(Float), True, 1))
        dr.forward_from(m.kt)
        d = float(np.asarray(dr.grad(v[0]))[0])
        assert (d > 0) == derivative, (u1, d)
        dr.clear_grad(v)
