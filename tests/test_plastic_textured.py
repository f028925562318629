"""Mitsuba's ``plastic`` and ``roughplastic`` with a textured ``diffuse_reflectance``: the
base colour is the texture's at each hit (rtref.materials.shading). rtref's path tracer
against Mitsuba's on the same file, the per-hit constant against Mitsuba's formula
evaluated on the texels, and a uniform texture against the constant colour in every
integrator (the value reaches each one: the rows of a textured base are zero)."""

from __future__ import annotations

import numpy as np
import pytest

import rtref
from helpers import mitsuba_file_estimate, render_np
from rtref.materials import shading
from rtref.materials.mitsuba_lobes import plastic_diffuse
from rtref.scene import SceneError
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare
from test_mitsuba_reader import ALPHA, SCENES

FILE = SCENES / "plastic-textured.xml"


@pytest.mark.slow
def test_path_agrees_with_mitsuba_and_an_ignored_texture_does_not():
    """Fails if the base is not the texture's value at the hit (nonlinear on the
    sphere's per-hit colour, the rough plastic's internal reflectance, the
    checkerboard's placement): the compare rejects at alpha 1e-3. The same render
    with the texture ignored (each base its texels' mean) must be rejected, so the
    scene can tell the two apart."""
    scene = rtref.load(FILE)
    ref = mitsuba_file_estimate(FILE, 32)
    test = render_estimate(scene, seed=1, integrator="path", spp=256)
    c = compare(test, ref, alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)

    ignored = render_estimate(_without_textures(scene), seed=1, integrator="path", spp=256)
    c = compare(ignored, ref, alpha=ALPHA)
    assert c.verdict != "same", (c.p_value, c.metrics)


def _without_textures(scene):
    """The scene with each textured plastic's base the constant mean of its texels."""
    import dataclasses

    for o in scene.objects:
        s = o.surface
        if s.texture is None:
            continue
        o.surface = dataclasses.replace(
            s, texture=None,
            plastic=s.plastic and dataclasses.replace(s.plastic, textured=False),
            rough_plastic=s.rough_plastic and dataclasses.replace(s.rough_plastic,
                                                                  textured=False))
    return scene


def test_the_surfaces_read_from_the_file():
    objs = rtref.load(FILE).objects
    ball, rough, board = (objs[k].surface for k in (1, 2, 3))
    assert ball.kp == 1.0 and ball.kd == 0.0 and ball.plastic.textured
    assert ball.plastic.nonlinear and ball.texture.scale == (1.0, -1.0)
    assert rough.kc == 1.0 and rough.rough_plastic.textured
    assert rough.texture.scale == pytest.approx((2.0, -1.5))
    # the texels' mean: Mitsuba's sampling share, no expected value
    assert rough.rough_plastic.diffuse == pytest.approx(
        np.asarray(rough.texture.pixels, np.float64).reshape(-1, 3).mean(0))
    assert board.plastic.textured and board.texture.filter == "nearest"
    assert board.plastic.diffuse == pytest.approx((0.5, 0.25, 0.45))


def test_the_per_hit_constant_is_mitsubas_formula_on_the_texture():
    """``D`` at a hit of the textured sphere equals ``plastic_diffuse`` (the constant
    plastic's float64 formula, nonlinear) of the texture's value there; fails if the
    texture is ignored, goes to C only, or nonlinear is dropped."""
    from rtref.core.backend import Array2f, Array3f, Float, UInt32
    from rtref.device.scene import build

    scene = rtref.load(FILE)
    dev = build(scene, 8, 6)
    textures = dict(dev.shading.textures)
    # the sphere's row: the one bilinear plastic texture
    (mat,) = [k for k, (name, *_) in dev.shading.bases.items()
              if name == "p_diffuse" and not textures[k].nearest]
    rng = np.random.default_rng(3)
    n = 64
    uv = rng.random((n, 2)).astype(np.float32)

    class Hit:
        material = UInt32(np.full(n, mat, np.uint32))
        uv_ = Array2f(Float(uv[:, 0]), Float(uv[:, 1]))

    hit = Hit()
    hit.uv = hit.uv_
    hit.ns = Array3f(0.0, 0.0, 1.0)  # seen from the front (one-sided plastics)
    m = dev.materials.at(hit.material, True, dev.effects)
    m, _ = dev.shading.apply(hit, m, Array3f(0.0, 0.0, 1.0), True)
    got = np.asarray(m.p_diffuse).T
    d = np.asarray(textures[mat].lookup(hit.uv), np.float64).T
    p = scene.objects[1].surface.plastic
    want = np.stack([plastic_diffuse(x, p.eta, p.nonlinear) for x in d])
    np.testing.assert_allclose(got, want, rtol=2e-6)
    assert np.ptp(want) > 0.1  # the texture varies over these hits


UNIFORM = """<scene version="3.0.0">
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 1, 4" target="0, -0.4, 0" up="0, 1, 0"/>
        </transform><film type="hdrfilm"><integer name="width" value="16"/>
        <integer name="height" value="12"/><rfilter type="box"/></film></sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/>
            <translate y="-1"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance"
            value="0.6, 0.6, 0.5"/></bsdf></bsdf></shape>
    <shape type="sphere"><point name="center" x="-0.6" y="-0.4" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="plastic"><boolean name="nonlinear" value="true"/>{a}</bsdf></shape>
    <shape type="sphere"><point name="center" x="0.6" y="-0.5" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="roughplastic"><float name="alpha" value="0.3"/>{b}</bsdf></shape>
    <emitter type="point"><point name="position" x="1" y="2.5" z="2"/>
        <rgb name="intensity" value="10, 9, 8"/></emitter>
</scene>"""


def _uniform(textured: bool):
    def base(c):
        if not textured:
            return f'<rgb name="diffuse_reflectance" value="{c}"/>'
        return (f'<texture type="checkerboard" name="diffuse_reflectance"><rgb name="color0" '
                f'value="{c}"/><rgb name="color1" value="{c}"/></texture>')

    return rtref.loads(UNIFORM.format(a=base("0.8, 0.2, 0.1"), b=base("0.1, 0.4, 0.7")),
                       source_name="uniform.xml")


@pytest.mark.parametrize("integrator", ["path", "whitted", "photon", "sppm"])
def test_a_uniform_texture_renders_as_the_constant_in_every_integrator(integrator):
    """A texture of one colour must give the constant plastic's render (same seed, the
    same samples; only D's float32 rounding differs). The rows of a textured base are
    zero, so an integrator that read a material before shading (or that the texture's
    value does not reach, as a photon map's stored material) renders those spheres
    black there and fails."""
    opts = dict(integrator=integrator, seed=2, spp=4, max_depth=4)
    const = render_np(_uniform(False), **opts)
    tex = render_np(_uniform(True), **opts)
    assert const.mean() > 0.01
    np.testing.assert_allclose(tex, const, rtol=1e-4, atol=1e-5)


def test_two_textured_lobes_are_refused():
    tex = ('<texture type="checkerboard" name="diffuse_reflectance"><rgb name="color0" '
           'value="0.1"/></texture>')
    xml = f"""<scene version="3.0.0"><shape type="sphere"><bsdf type="blendbsdf">
        <float name="weight" value="0.5"/><bsdf type="plastic">{tex}</bsdf>
        <bsdf type="roughplastic">{tex}</bsdf></bsdf></shape>
        <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
        <integer name="height" value="6"/></film></sensor></scene>"""
    with pytest.raises(SceneError, match="two textured lobes"):
        rtref.loads(xml, source_name="two.xml")


def test_textured_bases_are_opaque_terms_of_the_textured_plastics_only():
    scene = rtref.load(SCENES / "plastic.xml")
    assert shading.textured_bases([o.surface for o in scene.objects]) == {}


def test_the_converter_writes_the_textured_bases_back(tmp_path):
    """rtref -> Mitsuba XML -> rtref: the same plastics, textured, with the same texels
    and placement. Fails if the converter writes the texels' mean instead."""
    from rtref.convert import write_mitsuba_xml

    scene = rtref.load(FILE)
    out = tmp_path / "plastic-textured.xml"
    write_mitsuba_xml(scene, out)
    back = rtref.load(out)
    for a, b in zip(scene.objects, back.objects, strict=True):
        s, t = a.surface, b.surface
        assert (s.kp, s.kc, s.plastic, s.rough_plastic) == (t.kp, t.kc, t.plastic,
                                                            t.rough_plastic)
        assert (s.texture is None) == (t.texture is None)
        if s.texture is not None:
            np.testing.assert_allclose(t.texture.pixels, s.texture.pixels, atol=1e-6)
            assert t.texture.scale == pytest.approx(s.texture.scale)
            assert t.texture.offset == pytest.approx(s.texture.offset)
