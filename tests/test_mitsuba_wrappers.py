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
from helpers import mitsuba_file_estimate, np2, v2, v3
from rtref.core.backend import Float
from rtref.geometry.quadrics import _sphere_uv
from rtref.materials.bump import normal_map_normal, sphere_dpdu_dpdv
from rtref.materials.texture import ImageTexture
from rtref.scene import SceneError, SceneWarning
from rtref.scene.description import Transform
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
    """The reader's error for the shapes."""
    with pytest.raises(SceneError) as e:
        read(shapes, "r.xml")
    return str(e.value)


def test_a_refused_scene_leaves_no_mitsuba_objects_behind(mi):
    """A later Mitsuba render in the process traces every live BSDF, and a normal map of
    a checkerboard cannot be traced. What would make it fail: the refusal raised from a
    frame that holds the instantiated scene (the error's traceback keeps it alive) or
    its reference cycles left to a later collection."""
    with pytest.raises(SceneError) as e:
        read('<shape type="sphere"><bsdf type="normalmap"><texture type="checkerboard" '
             'name="normalmap"/><bsdf type="diffuse"/></bsdf></shape>', "r.xml")
    assert "normalmap" in str(e.value)
    ms = mi.load_dict({"type": "scene", "s": {"type": "sphere"}, "e": {"type": "constant"},
                       "c": {"type": "perspective",
                             "film": {"type": "hdrfilm", "width": 4, "height": 4}}})
    assert np.asarray(mi.render(ms, integrator=mi.load_dict({"type": "path"}),
                                spp=1)).shape == (4, 4, 3)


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
@pytest.mark.parametrize("name", ["checkerboard-floor", "mask-opacity", "normalmap-sphere",
                                  "normalmap-mesh", "film-crop", "textured-weights",
                                  "one-sided", "textured-roughness"])
def test_path_agrees_with_mitsuba_on_the_same_file(name):
    """Fails for a checkerboard's colours swapped (relmse 0.29) or bilinear (0.04); a
    mask's opacity swapped with 1 - opacity (0.05) or rtref's max_depth one more or
    one less than the file's (0.04, 0.05: Mitsuba's null interactions are bounces); a
    normal map's t = s x n (0.15) or x and y swapped (0.04), or on the smooth mesh its
    frame about the face normal (p 2e-5); a crop's offset negated or dropped; a
    textured weight's w taken as 1 - w (1.18) or a float checkerboard's grey value not
    swapped (0.90); one-sided BSDFs shaded from the back (0.20); textured alphas
    ignored (0.025), alpha_u and alpha_v swapped (0.034) or an isotropic textured
    alpha's alpha_v row left at its mean in a scene with anisotropy."""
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
    """A nested dielectric; Mitsuba's volpath, whose null interactions are no bounces."""
    two = '<bsdf type="twosided"><bsdf type="diffuse"/></bsdf>'
    msg = refused("""<shape type="sphere"><bsdf type="mask"><bsdf type="dielectric"/>
        </bsdf></shape>""")
    assert "r.xml:3:" in msg and "around a dielectric" in msg, msg
    msg = refused(f"""<integrator type="volpath"/><shape type="sphere"><bsdf type="mask">
        {two}</bsdf></shape>""")
    assert "r.xml:3:" in msg and "VolumetricPathIntegrator" in msg, msg


# ---- normalmap ----


def test_normal_map_normal_agrees_with_mitsubas_normalmap_on_a_sphere(mi):
    """Rays hit a rotated Mitsuba sphere, many at grazing angles (the flip of invalid
    normals); ``normalmap`` around a perfect mirror reflects about Mitsuba's shading
    normal, ``normalize(wo + wr)``. rtref's normal at the same points, from its own UV,
    normal and dp/du of the sphere, must match to float32 rounding. Fails for ``t = s x
    n`` (the other handedness), x and y swapped, the flip left out, or the texture's
    v not flipped."""
    rng = np.random.default_rng(RNG_SEED)
    nm = read("""<shape type="sphere"><bsdf type="normalmap"><texture type="bitmap"
        name="normalmap"><string name="filename" value="normalmap-waves.png"/><boolean
        name="raw" value="true"/><transform name="to_uv"><scale x="3" y="2"/><translate
        x="0.1" y="0.6"/></transform></texture><bsdf type="diffuse"/></bsdf></shape>"""
               ).objects[0].surface.bumpmap
    tex = ImageTexture.from_map(nm)
    r, R = 1.3, Transform(rotate=(0.1, -0.07, 0.3)).rotation_matrix()
    pos = np.array([0.5, -1, 2])
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R * r, pos
    scene = mi.load_dict({"type": "scene", "s": {
        "type": "sphere", "to_world": mi.ScalarTransform4f(M.astype(np.float32))}})
    bsdf = mi.load_dict({
        "type": "normalmap", "use_shadowing_function": False,
        "normalmap": {"type": "bitmap", "filename": str(SCENES / "normalmap-waves.png"),
                      "raw": True, "to_uv": mi.ScalarTransform3f(
                          np.array([[3, 0, 0.1], [0, 2, 0.6], [0, 0, 1]], np.float32))},
        "bsdf": {"type": "conductor", "material": "none"}})
    n_rays = 4000
    d_out = rng.normal(size=(n_rays, 3))
    d_out /= np.linalg.norm(d_out, axis=1, keepdims=True)
    side = np.cross(d_out, rng.normal(size=(n_rays, 3)))
    c = rng.uniform(0.005, 0.5, (n_rays, 1))  # n . wo at the hit
    target = side / np.linalg.norm(side, axis=1, keepdims=True) * r * np.sqrt(1 - c * c)
    o, d = (target + 8 * d_out) @ R.T + pos, -(d_out @ R.T)
    si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*o.T), mi.Vector3f(*d.T)))
    bs, weight = bsdf.sample(mi.BSDFContext(), si, 0.5, mi.Point2f(0.5, 0.5))
    wr = np2(si.to_world(bs.wo))
    ns_m = (wr - d) / np.linalg.norm(wr - d, axis=1, keepdims=True)
    p_l = (np2(si.p) - pos) @ R
    uv = np2(_sphere_uv(v3(p_l), Float(r)))
    du_l, _ = sphere_dpdu_dpdv(v3(p_l), r)
    n, du, wo = v3(p_l / r @ R.T), v3(np2(du_l) @ R.T), v3(-d)
    ns = np2(normal_map_normal(tex, v2(uv), n, du, wo))
    unflipped = np2(normal_map_normal(tex, v2(uv), n, du, v3(np2(n))))
    hit = np.asarray(si.is_valid()) & (np.asarray(weight)[0] > 0)
    st = uv * np2(tex.scale)[0] + np2(tex.offset)[0]
    px = st * [tex.width_px, tex.height_px] - 0.5
    ok = (hit & np.all(np.abs(px - np.round(px)) > 1e-3, axis=1)
          & (np.abs(p_l[:, 2] / r) < 0.98) & (np.abs(np.sum(np2(n) * wr, 1)) > 1e-3))
    assert ok.sum() > 0.5 * n_rays
    flipped = np.any(ns != unflipped, axis=1)
    assert (flipped & ok).sum() > 20  # the flip_invalid_normals branch is exercised
    assert np.median(np.linalg.norm(ns - np2(n), axis=1)[ok]) > 0.1  # the map matters
    assert np.linalg.norm(ns - ns_m, axis=1)[ok].max() < 2e-4


def test_a_normal_map_is_refused_where_it_would_not_be_exact():
    """Normals on or below the surface (blue <= 1/2), a cylinder (rtref's tube of facets
    has other tangents), inside another BSDF, a non-bitmap texture."""
    bitmap = '<texture type="bitmap" name="normalmap"><string name="filename" ' \
             'value="{}"/></texture>'
    msg = refused(f"""<shape type="sphere"><bsdf type="normalmap">{bitmap.format(
        "bitmap-ramp.png")}<bsdf type="diffuse"/></bsdf></shape>
        <shape type="cylinder"><bsdf type="normalmap">{bitmap.format("normalmap-waves.png")}
        <bsdf type="diffuse"/></bsdf></shape>
        <shape type="sphere"><bsdf type="twosided"><bsdf type="normalmap">{bitmap.format(
        "normalmap-waves.png")}<bsdf type="diffuse"/></bsdf></bsdf></shape>
        <shape type="sphere"><bsdf type="normalmap"><texture type="checkerboard"
        name="normalmap"/><bsdf type="diffuse"/></bsdf></shape>""")
    for line, what in [(3, "texels of blue <= 0.5"), (4, "a normal map on a cylinder"),
                       (6, "a normalmap inside another BSDF"),
                       (7, "the normals must be a bitmap")]:
        assert f"r.xml:{line}:" in msg and what in msg, (line, what, msg)


# ---- Film crops ----


def _rays(cam, width, height, film):
    from rtref.device.camera import Camera as DeviceCamera

    r = DeviceCamera.from_description(cam, width, height).ray(v2(film))
    return np2(r.d)


def test_a_crop_pixel_is_the_full_films_pixel_shifted_by_the_offset():
    """The reader's FilmCrop: the film is the crop's size, the fov the full film's; the
    ray through position (x, y) of the crop is the full film's ray through (x + 32,
    y + 16); at twice the size the same window is sampled twice as finely (the
    override semantics of FilmCrop). Fails for the offset's sign, the fov applied to
    the crop's width, or the crop dropped."""
    import dataclasses

    scene = load_quiet(SCENES / "film-crop.xml")
    cam = scene.camera
    assert (scene.render.width, scene.render.height) == (48, 32)
    assert (cam.crop.full_width, cam.crop.full_height, cam.crop.x, cam.crop.y) == (
        96, 64, 32, 16)
    film = np.random.default_rng(RNG_SEED).uniform(0, 1, (500, 2)) * [48, 32]
    full = dataclasses.replace(cam, crop=None)
    np.testing.assert_allclose(_rays(cam, 48, 32, film),
                               _rays(full, 96, 64, film + [32, 16]), atol=1e-6)
    np.testing.assert_allclose(_rays(cam, 96, 64, 2 * film), _rays(cam, 48, 32, film),
                               atol=1e-6)


@pytest.mark.slow
def test_mitsubas_crop_at_another_size_scales_the_film_and_window_together():
    """The validation and the converter's round trip render Mitsuba's file at other
    sizes: the crop is scaled with the film (exact here, all multiples of 16), so
    Mitsuba's 24 x 16 render agrees with rtref's window at 24 x 16; a size that would
    need fractional pixels (here: another aspect ratio) is refused. Fails for the
    window not scaled with the film."""
    import mitsuba as mi

    from rtref.scene.mitsuba_reader import mitsuba_scene
    from rtref.validation.stats import Estimate

    path = SCENES / "film-crop.xml"
    ms, integ = mitsuba_scene(path, "path", 24, 16, 4)
    assert tuple(ms.sensors()[0].film().size()) == (48, 32)
    assert tuple(ms.sensors()[0].film().crop_offset()) == (16, 8)
    ref = Estimate.from_renders([np.asarray(mi.render(ms, integrator=integ, spp=32,
                                                      seed=s), np.float64) for s in range(16)])
    test = render_estimate(load_quiet(path), seed=1, integrator="path", spp=256,
                           width=24, height=16)
    c = compare(test, ref, alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)
    with pytest.raises(SceneError, match="cannot be rendered at 24 x 20 exactly"):
        mitsuba_scene(path, "path", 24, 20, 4)  # another aspect ratio


def test_the_converter_writes_the_crop_scaled_and_says_where_it_rounds():
    """The window at 30 x 20 is the file's scaled by 5/8 (exact); 24 x 20 is no scale
    of the film, and the converter says so."""
    from rtref.convert import convert

    scene = load_quiet(SCENES / "film-crop.xml")
    c = convert(scene, width=30, height=20)
    film = c.to_dict()["sensor"]["film"]
    assert c.exact and [film[k] for k in ("width", "height", "crop_offset_x",
                                          "crop_offset_y", "crop_width", "crop_height")] \
        == [60, 40, 20, 10, 30, 20]
    c = convert(scene, width=24, height=20)
    assert any("not a whole scale of the film" in w for w in c.warnings)
