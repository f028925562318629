"""Values textures set at each hit beside the colour (:mod:`rtref.scene.textured`):
Mitsuba's ``blendbsdf`` with a textured ``weight`` and ``mask`` with a textured
``opacity`` as the Mitsuba reader maps them, and their grey values.

Grey values are compared with Mitsuba's own textures' ``eval_1`` at the same points;
the scene ``scenes/mitsuba/textured-weights.xml`` is rendered by rtref and by Mitsuba
from the file (tests/test_mitsuba_wrappers.py, ``test_path_agrees_with_mitsuba_on_the_
same_file``) and written back by the converter (tests/test_convert_roundtrip.py).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import np2, v2
from rtref.materials.texture import ImageTexture
from rtref.scene import SceneError, SceneWarning
from rtref.scene.textured import GreyMap
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare

SCENES = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba"
RNG_SEED = 11
SENSOR = """<sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
    <integer name="height" value="6"/><rfilter type="box"/></film></sensor>
    <emitter type="constant"/>"""
RAMP = """<texture type="bitmap" name="{name}"><string name="filename" value="bitmap-ramp.png"/>
    <transform name="to_uv"><scale x="2" y="-1.5"/><translate x="0.3" y="0.1"/></transform>
</texture>"""
CHECKER = """<texture type="checkerboard" name="{name}">
    <float name="color0" value="0.15"/><float name="color1" value="0.9"/>
    <transform name="to_uv"><scale x="3" y="2.5"/><translate x="0.3" y="0.1"/></transform>
</texture>"""
RGB_CHECKER = """<texture type="checkerboard" name="{name}">
    <rgb name="color0" value="0.8, 0.1, 0.3"/><rgb name="color1" value="0.1, 0.6, 0.2"/>
</texture>"""
RED = '<bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.2, 0.1"/></bsdf>'
GOLD = ('<bsdf type="roughconductor"><string name="material" value="Au"/>'
        '<float name="alpha" value="0.2"/></bsdf>')


@pytest.fixture(scope="module")
def mi():
    import mitsuba as mi  # after rtref, which chose a working libLLVM

    mi.set_variant("llvm_ad_rgb")
    return mi


def read(shapes: str, name: str = "w.xml"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return rtref.loads(f'<scene version="3.0.0">{SENSOR}{shapes}</scene>',
                           base_dir=SCENES, source_name=name)


def blend(weight: str) -> str:
    return (f'<shape type="sphere"><bsdf type="twosided"><bsdf type="blendbsdf">'
            f'{weight.format(name="weight")}{RED}{GOLD}</bsdf></bsdf></shape>')


@pytest.mark.parametrize("texture", [RAMP, CHECKER, RGB_CHECKER],
                         ids=["bitmap", "float-checkerboard", "rgb-checkerboard"])
def test_a_weights_grey_value_is_mitsubas_eval_1(mi, texture):
    """rtref's grey texture of the reader's weight against Mitsuba's own texture's
    ``eval_1`` at 20000 random uv, off the texels' edges (where the two renderers pick
    sides differently: rtref.materials.texture). Fails for a colour image's first
    channel or mean in place of its luminance, or the checkerboard's colours not
    swapped (its ``eval_1`` puts color0 where ``eval`` puts color1)."""
    mix = read(blend(texture)).objects[0].surface.mix
    assert isinstance(mix.weight, GreyMap)
    tex = ImageTexture.from_map(mix.weight)
    resolver = mi.file_resolver()
    resolver.prepend(str(SCENES))
    mtex = mi.load_string(texture.format(name="w").replace(
        "<texture ", '<texture version="3.0.0" ', 1))
    uv = np.random.default_rng(RNG_SEED).uniform(-3, 3, (20000, 2))
    si = mi.SurfaceInteraction3f()
    si.uv = mi.Point2f(uv[:, 0], uv[:, 1])
    ours, theirs = np.asarray(tex.grey(v2(uv))), np.asarray(mtex.eval_1(si))
    p = (uv * np2(tex.scale)[0] + np2(tex.offset)[0]) * [tex.width_px, tex.height_px]
    off_edges = np.all(np.abs(p - np.round(p)) > 1e-4, axis=1)
    assert off_edges.mean() > 0.99
    # 8-bit sRGB decoded in float64 here, in float32 by Mitsuba: a few ulps
    np.testing.assert_allclose(ours[off_edges], theirs[off_edges], rtol=0, atol=3e-6)


def test_a_textured_blend_holds_both_ends_and_its_mean():
    """``(1 - w) a + w b``: the ends are the two BSDFs, the surface's own weights those
    at the texture's mean (what decides which lobes the kernels have). Fails for the
    ends swapped or the mean taken as 1/2."""
    s = read(blend(CHECKER)).objects[0].surface
    assert (s.mix.at0.kd, s.mix.at0.kg, s.mix.at1.kd, s.mix.at1.kg) == (1.0, 0.0, 0.0, 1.0)
    assert s.mix.at0.color == pytest.approx((0.8, 0.2, 0.1))
    m = (0.15 + 0.9) / 2  # the 2 x 2 image's mean
    assert s.kg == pytest.approx(m) and s.kd == pytest.approx(1 - m)
    assert s.rough is not None and s.mix.at1.rough == s.rough


def test_a_textured_mask_is_straight_through_at_zero_opacity():
    """Opacity w: ``(1 - w)`` a thin dielectric of index 1, ``w`` the nested BSDF."""
    s = read(f"""<shape type="sphere"><bsdf type="mask">{CHECKER.format(name="opacity")}
        <bsdf type="twosided">{RED}</bsdf></bsdf></shape>""").objects[0].surface
    assert (s.mix.at0.kh, s.mix.at0.thin_eta, s.mix.at0.kd) == (1.0, 1.0, 0.0)
    assert (s.mix.at1.kh, s.mix.at1.kd) == (0.0, 1.0)
    assert s.kh == pytest.approx(1 - (0.15 + 0.9) / 2) and s.thin_eta == 1.0


def test_two_textured_weights_in_one_surface_are_refused():
    """rtref's surface has one textured weight: nested ones fail with the location of
    the outer blend."""
    inner = (f'<bsdf type="blendbsdf">{RAMP.format(name="weight")}{RED}'
             f'<bsdf type="diffuse"/></bsdf>')
    with pytest.raises(SceneError) as e:
        read(f"""<shape type="sphere"><bsdf type="twosided"><bsdf type="blendbsdf">
            {CHECKER.format(name="weight")}{inner}{GOLD}</bsdf></bsdf></shape>""", "r.xml")
    msg = str(e.value)
    assert "r.xml:3:" in msg and "textured weight mixed with another" in msg, msg


def _scene():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return rtref.load(SCENES / "textured-weights.xml")


def test_whitted_reads_the_weights_at_the_hit():
    """Whitted against rtref's path tracer on Whitted's light paths (``subset``, as the
    validation suite compares them) on the file: the same expectation. Fails where
    Whitted's shading reads the surface's mean weights instead of the texture's."""
    scene = _scene()
    test = render_estimate(scene, seed=1, integrator="whitted", spp=64)
    ref = render_estimate(scene, seed=2, integrator="path", subset="whitted", spp=256)
    c = compare(test, ref, alpha=1e-3)
    assert c.verdict == "same", (c.p_value, c.metrics)


def test_photon_mapping_reads_the_weights_at_the_hit():
    """Photon mapping against rtref's path tracer on the file: the same expectation but
    for the photon map's blur, so the mean over the image agrees within 3 %. Fails
    where the camera's paths read the surface's mean weights instead. Photons traced
    with the mean weights change the image by less than this resolves (the validation
    family's photon verdicts compare per pixel)."""
    scene = _scene()
    ref = np.asarray(rtref.render(scene, integrator="path", spp=256, seed=3), np.float64)
    other = np.asarray(rtref.render(scene, integrator="photon", spp=64, seed=3),
                       np.float64)
    assert other.mean() == pytest.approx(ref.mean(), rel=0.03)


# ---- textured microfacet roughness ----


def test_a_textured_alpha_is_read_at_each_hit_and_its_mean_is_the_lobes():
    """A textured ``alpha`` (isotropic) becomes a ParamMap of the lobe, the lobe's own
    alpha the texels' mean; in a scene with an anisotropic lobe its grey value sets the
    alpha_v row too (else the isotropic lobe turns anisotropic where the texture differs
    from its mean: caught by the file's render, textured-roughness.xml). Fails for the
    checkerboard's grey value not swapped or the mean taken from color0."""
    from rtref.materials.shading import param_fields

    s = read(f"""<shape type="sphere"><bsdf type="roughdielectric">
        {CHECKER.format(name="alpha")}</bsdf></shape>""").objects[0].surface
    (p,) = s.param_maps
    assert (p.lobe, p.name) == ("rough_dielectric", "alpha")
    assert s.rough_dielectric.alpha == pytest.approx((0.15 + 0.9) / 2)
    assert s.rough_dielectric.alpha_v is None
    assert param_fields(s, p) == ("q_alpha", "q_alpha_v")
    assert np.asarray(p.map.pixels)[0, 0, 0] == pytest.approx(0.9)  # eval_1: swapped


def test_textured_alpha_u_and_alpha_v_stay_anisotropic_with_equal_means():
    """Mitsuba's textured carbon (docs scene bsdf_roughconductor_textured_carbon.xml):
    two checkerboards with the colours swapped have the same mean, but the lobe is
    anisotropic wherever they differ. Fails where alpha_v is left isotropic because the
    means are equal."""
    swapped = CHECKER.replace('"0.15"', '"x"').replace('"0.9"', '"0.15"').replace(
        '"x"', '"0.9"')
    s = read(f"""<shape type="sphere"><bsdf type="roughconductor">
        {CHECKER.format(name="alpha_u")}{swapped.format(name="alpha_v")}</bsdf></shape>
        """).objects[0].surface
    assert s.rough.alpha == pytest.approx(s.rough.alpha_v)
    assert sorted(p.name for p in s.param_maps) == ["alpha", "alpha_v"]
