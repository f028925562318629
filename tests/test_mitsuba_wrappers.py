"""Mitsuba's ``checkerboard``, nearest ``bitmap``, ``mask``, ``normalmap`` and film crops
as the Mitsuba reader maps them (:mod:`rtref.scene.mitsuba_bsdfs`,
:mod:`rtref.scene.mitsuba_objects`).

Values are compared with Mitsuba's own plugins at the same points (``mi.load_dict``);
the scene files ``scenes/mitsuba/<plugin>-*.xml`` are rendered by rtref's path tracer
from what the reader made of them and by Mitsuba's ``path`` from the file itself, and
compared pixel by pixel (:func:`rtref.validation.stats.compare`). Each test names the
error it catches; each was injected in the reader or the texture while writing it.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import mitsuba_file_estimate, np2, v2
from rtref.materials.texture import ImageTexture
from rtref.scene import SceneError, SceneWarning
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare

SCENES = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba"
ALPHA = 1e-3
RNG_SEED = 7
SENSOR = """<sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
    <integer name="height" value="6"/><rfilter type="box"/></film></sensor>
    <emitter type="constant"/>"""


@pytest.fixture(scope="module")
def mi():
    import mitsuba as mi  # after rtref, which chose a working libLLVM

    mi.set_variant("llvm_ad_rgb")
    return mi


def load_quiet(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return rtref.load(path)


def read(shapes: str, name: str = "w.xml"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return rtref.loads(f'<scene version="3.0.0">{SENSOR}{shapes}</scene>',
                           base_dir=SCENES, source_name=name)


def refused(shapes: str) -> str:
    with pytest.raises(SceneError) as e:
        read(shapes, "r.xml")
    return str(e.value)


# ---- checkerboard and nearest bitmaps ----

CHECKER = """<texture type="checkerboard" name="reflectance">
    <rgb name="color0" value="0.8, 0.7, 0.3"/><rgb name="color1" value="0.1, 0.2, 0.4"/>
    <transform name="to_uv"><scale x="3" y="-2.5"/><translate x="0.3" y="0.1"/></transform>
</texture>"""
NEAREST = """<texture type="bitmap" name="reflectance">
    <string name="filename" value="bitmap-ramp.png"/><string name="filter_type" value="nearest"/>
    <transform name="to_uv"><scale x="0.5" y="1.5"/><translate x="0.25" y="0.1"/></transform>
</texture>"""


def mitsuba_texture(mi, xml: str):
    """Mitsuba's own texture of an XML snippet, file names resolved in SCENES."""
    resolver = mi.file_resolver()
    resolver.prepend(str(SCENES))
    return mi.load_string(xml.replace("<texture ", '<texture version="3.0.0" ', 1))


@pytest.mark.parametrize("texture", [CHECKER, NEAREST], ids=["checkerboard", "nearest"])
def test_image_texture_returns_mitsubas_value_off_the_cell_edges(mi, texture):
    """rtref's texture of the reader's ImageMap against Mitsuba's own texture at 20000
    random uv: the same value exactly wherever the point is 1e-4 cells from an edge
    (there the two renderers pick sides differently, module docstring of
    rtref.materials.texture). Fails for the checkerboard's colours swapped, its cells
    not flipped in v, bilinear filtering in place of nearest, or a to_uv misread."""
    surface = read(f'<shape type="sphere"><bsdf type="diffuse">{texture}</bsdf></shape>'
                   ).objects[0].surface
    tex = ImageTexture.from_map(surface.texture)
    assert tex.nearest
    mtex = mitsuba_texture(mi, texture)
    uv = np.random.default_rng(RNG_SEED).uniform(-3, 3, (20000, 2))
    si = mi.SurfaceInteraction3f()
    si.uv = mi.Point2f(uv[:, 0], uv[:, 1])
    ours, theirs = np2(tex.lookup(v2(uv))), np2(mtex.eval(si))
    p = (uv * np2(tex.scale)[0] + np2(tex.offset)[0]) * [tex.width_px, tex.height_px]
    inside = np.all(np.abs(p - np.round(p)) > 1e-4, axis=1)
    assert inside.mean() > 0.99
    # the same texel; 8-bit sRGB decoded in float64 here, in float32 by Mitsuba: a few
    # ulps (neighbouring texels of the ramp differ by > 1e-3)
    np.testing.assert_allclose(ours[inside], theirs[inside], rtol=0, atol=2e-6)


def test_a_checkerboard_is_refused_as_a_bump_height_or_with_textured_colours():
    """Mitsuba's checkerboard has no height gradient and its grey value swaps the
    colours; a colour that is itself a texture is no 2 x 2 image."""
    msg = refused("""<shape type="sphere"><bsdf type="bumpmap">
        <texture type="checkerboard"/><bsdf type="diffuse"/></bsdf></shape>
        <shape type="sphere"><bsdf type="diffuse"><texture type="checkerboard"
            name="reflectance"><texture type="bitmap" name="color0"><string
            name="filename" value="bitmap-ramp.png"/></texture></texture></bsdf></shape>""")
    assert "r.xml:4:" in msg and "checkerboard as a bump height" in msg, msg
    assert "r.xml:5:" in msg and "'color0': found a texture" in msg, msg


# ---- Whole files against Mitsuba's render of them ----


@pytest.mark.slow
@pytest.mark.parametrize("name", ["checkerboard-floor", "mask-opacity"])
def test_path_agrees_with_mitsuba_on_the_same_file(name):
    """Fails for a checkerboard's colours swapped (relmse 0.29) or bilinear (0.04); a
    mask's opacity swapped with 1 - opacity (0.05) or rtref's max_depth one more or
    one less than the file's (0.04, 0.05: Mitsuba's null interactions are bounces)."""
    path = SCENES / f"{name}.xml"
    test = render_estimate(load_quiet(path), seed=1, integrator="path", spp=256)
    c = compare(test, mitsuba_file_estimate(path, 32), alpha=ALPHA)
    assert c.verdict == "same", (name, c.p_value, c.metrics)


# ---- mask ----


def test_a_mask_is_its_bsdf_times_opacity_plus_a_thin_dielectric_of_index_one():
    """Opacity a: the nested lobes scaled by a, k_h = 1 - a at relative index 1 (which
    reflects nothing). Fails for the weights swapped."""
    s = read("""<shape type="sphere"><bsdf type="mask"><float name="opacity" value="0.3"/>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.5,
        0.25, 0.1"/></bsdf></bsdf></bsdf></shape>""").objects[0].surface
    assert s.kh == pytest.approx(0.7) and s.thin_eta == 1.0
    assert s.kd == pytest.approx(0.3) and s.color == pytest.approx((0.5, 0.25, 0.1))


def test_a_mask_is_refused_where_it_would_not_be_exact():
    """Textured opacity; a one-sided nested BSDF (the mask shows its black back); a
    nested dielectric; Mitsuba's volpath, whose null interactions are no bounces."""
    diffuse = '<bsdf type="diffuse"/>'
    two = f'<bsdf type="twosided">{diffuse}</bsdf>'
    msg = refused(f"""<shape type="sphere"><bsdf type="mask"><texture type="bitmap"
        name="opacity"><string name="filename" value="bitmap-ramp.png"/></texture>{two}
        </bsdf></shape>
        <shape type="sphere"><bsdf type="mask">{diffuse}</bsdf></shape>
        <shape type="sphere"><bsdf type="mask"><bsdf type="dielectric"/></bsdf></shape>""")
    for line, what in [(3, "'opacity' must be a constant"), (6, "one-sided BSDF"),
                       (7, "around a dielectric")]:
        assert f"r.xml:{line}:" in msg and what in msg, (line, what, msg)
    msg = refused(f"""<integrator type="volpath"/><shape type="sphere"><bsdf type="mask">
        {two}</bsdf></shape>""")
    assert "r.xml:3:" in msg and "VolumetricPathIntegrator" in msg, msg
