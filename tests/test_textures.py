"""Image textures and bump maps: texel conventions, Mitsuba agreement, analytic bumps.

Conventions under test (``rtref.materials.texture``): texel (i, j) of an H x W image (row
i from the top) is centred at ``s = (j + 0.5) / W``, ``t = 1 - (i + 0.5) / H``; repeat
wrapping; bilinear between centres; Mitsuba's ``bitmap`` agrees at ``uv = (s, 1 - t)``.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from rtref.backend import Array2f, Array3f, Float, TensorXf, UInt32, dr
from rtref.geometry.shapes import BOTTOM, SIDE, TOP, _sphere_uv
from rtref.io.images import read_image, srgb_decode
from rtref.materials.bump import (
    bump_normal,
    cylinder_dpdu_dpdv,
    light_mask,
    plane_dpdu_dpdv,
    shading_normal,
    shadow_terminator,
    sphere_dpdu_dpdv,
)
from rtref.materials.texture import LUMINANCE, ImageTexture, as_rgb
from rtref.scene.description import BumpMap, ImageMap, Transform

RNG_SEED = 4


def np2(a) -> np.ndarray:
    """A Dr.Jit array (N-vector of lanes) as numpy (lanes, N)."""
    return np.asarray(a).T if np.asarray(a).ndim == 2 else np.asarray(a)


def v3(a: np.ndarray) -> Array3f:
    """numpy (lanes, 3) as an Array3f; :func:`v2` likewise for (lanes, 2)."""
    return Array3f(*(Float(np.ascontiguousarray(c, dtype=np.float32)) for c in a.T))


def v2(a: np.ndarray) -> Array2f:
    return Array2f(*(Float(np.ascontiguousarray(c, dtype=np.float32)) for c in a.T))


def reference_bilinear(pixels: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The documented convention, in float64 numpy: repeat, bilinear, t = 0 at the bottom."""
    h, w = pixels.shape[:2]
    up = pixels[::-1].astype(np.float64)  # row k = k-th row from the bottom
    x, y = s * w - 0.5, t * h - 0.5
    i, j = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - i)[:, None], (y - j)[:, None]

    def at(jj, ii):
        return up[jj % h, ii % w]

    return ((1 - fy) * ((1 - fx) * at(j, i) + fx * at(j, i + 1))
            + fy * ((1 - fx) * at(j + 1, i) + fx * at(j + 1, i + 1)))


@pytest.fixture
def image() -> np.ndarray:
    return np.random.default_rng(RNG_SEED).random((4, 5, 3), dtype=np.float32)


def lookup(tex: ImageTexture, u, v) -> np.ndarray:
    return np2(tex.lookup(Array2f(Float(u), Float(v))))


# ---- Texel lookups ----


def test_texel_centres_and_bottom_row(image):
    h, w = image.shape[:2]
    tex = ImageTexture(image)
    i, j = np.mgrid[0:h, 0:w]
    s, t = (j.ravel() + 0.5) / w, 1 - (i.ravel() + 0.5) / h
    np.testing.assert_allclose(lookup(tex, s, t), image.reshape(-1, 3), atol=1e-6)
    # (s, t) = (0.5/W, 0.5/H) is the bottom-left texel, the last row of the array.
    np.testing.assert_allclose(lookup(tex, [0.5 / w], [0.5 / h])[0], image[-1, 0], atol=1e-6)


def test_wrap_around_scale_and_offset(image):
    h, w = image.shape[:2]
    base = ImageTexture(image)
    s0, t0 = np.array([0.5 / w, 2.5 / w]), np.array([0.5 / h, 3.5 / h])
    for k, m in [(1, 0), (-2, 3), (7, -5)]:  # whole periods in s and t
        np.testing.assert_allclose(lookup(base, s0 + k, t0 + m), lookup(base, s0, t0),
                                   atol=1e-5)
    # s = 0 lies between the last column and the first: their mean (the wrap seam).
    mid = lookup(base, [0.0], [0.5 / h])[0]
    np.testing.assert_allclose(mid, 0.5 * (image[-1, 0] + image[-1, -1]), atol=1e-6)
    # Scale and offset: uv -> (2u + 0.25, 3v - 0.5) hits texel (row 1, column 3).
    tex = ImageTexture(image, scale=(2.0, 3.0), offset=(0.25, -0.5))
    s, t = (3 + 0.5) / w, 1 - (1 + 0.5) / h
    np.testing.assert_allclose(lookup(tex, [(s - 0.25) / 2], [(t + 0.5) / 3])[0], image[1, 3],
                               atol=1e-5)


def test_bilinear_midpoints_and_random_points(image):
    h, w = image.shape[:2]
    tex = ImageTexture(image)
    # Halfway between columns 1 and 2 of row 2, and between rows 0 and 1 of column 4.
    a, b = lookup(tex, [2.0 / w, 4.5 / w], [1 - 2.5 / h, 1 - 1.0 / h])
    np.testing.assert_allclose(a, 0.5 * (image[2, 1] + image[2, 2]), atol=1e-6)
    np.testing.assert_allclose(b, 0.5 * (image[0, 4] + image[1, 4]), atol=1e-6)
    st = np.random.default_rng(RNG_SEED).uniform(-3, 3, (2, 2000)).astype(np.float32)
    np.testing.assert_allclose(lookup(tex, *st), reference_bilinear(image, *st), atol=1e-5)


def test_lookup_and_gradient_equal_drjit_texture2f(image):
    """rtref's own bilinear lookup against Dr.Jit's Texture2f (linear filter, repeat),
    an independent implementation of the same convention, far outside [0, 1) too."""
    from rtref.backend import Texture2f

    tex = ImageTexture(image, scale=(1.5, 2.0), offset=(0.1, -0.3))
    ref = Texture2f(TensorXf(np.ascontiguousarray(image[::-1])), use_accel=False,
                    filter_mode=dr.FilterMode.Linear, wrap_mode=dr.WrapMode.Repeat)
    rng = np.random.default_rng(RNG_SEED)
    uv = np.concatenate([rng.uniform(-40, 40, (4000, 2)), rng.uniform(0, 1, (4000, 2))])
    uv = v2(uv.astype(np.float32))
    want = np.asarray(ref.eval(tex.st(uv)))[:3].T
    np.testing.assert_allclose(np2(tex.lookup(uv)), want, rtol=1e-5, atol=2e-6)


def test_equal_channels_are_stored_once(image):
    """A colour image with R = G = B is stored as one channel: the same values as
    three, a third of the gathers; :attr:`tensor` still shows three channels, and
    setting three different ones stores three."""
    grey = np.repeat(image[..., :1], 3, axis=2)
    tex = ImageTexture(grey)
    assert tex.channels == 1 and tex.tensor.shape == (4, 5, 3)
    uv = v2(np.random.default_rng(RNG_SEED).uniform(-2, 2, (500, 2)).astype(np.float32))
    three = ImageTexture(grey)
    three.set_tensor(TensorXf(np.ascontiguousarray(grey[::-1])))
    assert three.channels == 3
    np.testing.assert_array_equal(np2(tex.lookup(uv)), np2(three.lookup(uv)))
    np.testing.assert_array_equal(np2(tex.grey(uv)), np2(three.grey(uv)))
    np.testing.assert_array_equal(np2(tex.grey_grad(uv)), np2(three.grey_grad(uv)))
    with pytest.raises(ValueError, match=r"shape \(4, 5, 1\), expected \(4, 5, 3\)"):
        tex.set_tensor(TensorXf(np.zeros((4, 5, 1), np.float32)))


def test_grey_is_luminance_and_bump_maps_store_grey(image):
    tex = ImageTexture(image)
    uv = Array2f(Float([0.1, 0.7]), Float([0.3, 0.9]))
    rgb = np2(tex.lookup(uv))
    np.testing.assert_allclose(np2(tex.grey(uv)), rgb @ np.array(LUMINANCE), atol=1e-6)
    bump = ImageTexture.from_map(BumpMap(file=None, pixels=image, height=2.0))
    assert bump.is_grey and bump.tensor.shape == (4, 5, 1)
    np.testing.assert_allclose(np2(bump.grey(uv)), np2(tex.grey(uv)), atol=1e-6)
    np.testing.assert_allclose(np2(bump.lookup(uv)), np2(bump.grey(uv))[:, None].repeat(3, 1),
                               atol=1e-7)
    assert not ImageTexture.from_map(ImageMap(file=None, pixels=image)).is_grey


def test_texels_are_differentiable(image):
    tex = ImageTexture(image)
    data = dr.zeros(type(tex.tensor), tex.tensor.shape) + tex.tensor
    dr.enable_grad(data)
    tex.set_tensor(data)
    c = tex.lookup(Array2f(Float(2.0 / 5), Float(0.5)))  # four texels, weight 1/4 each
    dr.backward(c.x)
    g = np.asarray(dr.grad(data))[..., 0]
    assert np.isclose(g.sum(), 1.0) and np.count_nonzero(g) == 4


# ---- Image inputs (through the loader) ----


@pytest.mark.parametrize("mode", ["L", "RGB", "RGBA", "I;16"])
def test_grey_rgb_rgba_16bit_files(tmp_path, mode):
    rng = np.random.default_rng(RNG_SEED)
    if mode == "I;16":
        enc = rng.integers(0, 65536, (3, 4), dtype=np.uint16)
        expect = np.repeat(srgb_decode(enc / 65535.0)[..., None], 3, 2)
    else:
        channels = {"L": 1, "RGB": 3, "RGBA": 4}[mode]
        enc = rng.integers(0, 256, (3, 4, channels), dtype=np.uint8).squeeze()
        rgb = np.repeat(enc[..., None], 3, 2) if mode == "L" else enc[..., :3]
        expect = srgb_decode(rgb / 255.0)  # alpha ignored
    path = tmp_path / "img.png"
    Image.fromarray(enc).save(path)
    tex = ImageTexture.from_map(ImageMap(file=path, pixels=read_image(path)))
    i, j = np.mgrid[0:3, 0:4]
    got = lookup(tex, (j.ravel() + 0.5) / 4, 1 - (i.ravel() + 0.5) / 3)
    np.testing.assert_allclose(got, expect.reshape(-1, 3), atol=2e-6)


def test_array_shapes_and_rejections():
    g = np.linspace(0, 1, 6, dtype=np.float32).reshape(2, 3)
    rgba = np.dstack([g, g, g, np.zeros_like(g)])
    for a in (g, g[..., None], rgba):
        np.testing.assert_array_equal(as_rgb(a), np.dstack([g, g, g]))
    for bad in (g.astype(np.uint8), np.zeros((2, 3, 2), np.float32), np.zeros((0, 3, 3)),
                np.full((2, 2, 3), np.nan, np.float32)):
        with pytest.raises(ValueError):
            as_rgb(bad)


# ---- Bump maps: analytic ----


def plane_bump(pixels, height, scale, u, v):
    """The shading normal of the plane z = 0 (u = x, v = y) under a grey bump map."""
    tex = ImageTexture(pixels, scale=scale, grey=True)
    p = np.c_[u, v, 0 * u]
    du, dv = plane_dpdu_dpdv(v3(p))
    return np2(shading_normal(tex, height, v2(p[:, :2]), v3(0 * p + [0, 0, 1]), du, dv))


def test_constant_bump_map_changes_nothing():
    rng = np.random.default_rng(RNG_SEED)
    const = np.full((8, 8, 3), 0.6, np.float32)
    u, v = rng.random(100), rng.random(100)
    np.testing.assert_allclose(plane_bump(const, 5.0, (3.0, 3.0), u, v), [[0, 0, 1]] * 100,
                               atol=1e-7)
    # On a sphere too, including the flip step for a viewer on the normal's side.
    p = rng.normal(size=(100, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    tex = ImageTexture(const, grey=True)
    du, dv = sphere_dpdu_dpdv(v3(p), 1.0)
    ns = shading_normal(tex, 5.0, _sphere_uv(v3(p), Float(1.0)), v3(p), du, dv, wo=v3(p))
    np.testing.assert_allclose(np2(ns), p, atol=1e-6)


@pytest.mark.parametrize("axis", [0, 1])
def test_linear_ramp_tilts_normal_by_atan_height_slope(axis):
    w = 16
    a = 0.05  # grey value per texel
    ramp = a * np.arange(w, dtype=np.float32)
    # axis 0: g grows along s (columns); axis 1: along t (rows, bottom to top).
    g = np.tile(ramp, (w, 1)) if axis == 0 else np.tile(ramp[::-1, None], (1, w))
    height, scale = 0.7, (2.0, 2.0)
    slope = a * w * scale[axis]  # dg/du (or dg/dv): a per texel, W texels per unit s
    rng = np.random.default_rng(RNG_SEED)
    # Stay inside [1/W, 1 - 1/W] of s (or t), away from the seam cell where g wraps.
    inner = rng.uniform(1.05 / w, 1 - 1.05 / w, 50) / scale[axis]
    other = rng.random(50)
    u, v = (inner, other) if axis == 0 else (other, inner)
    ns = plane_bump(np.dstack([g] * 3), height, scale, u, v)
    k = height * slope
    tilt = np.arccos(np.clip(ns[:, 2], -1, 1))
    np.testing.assert_allclose(tilt, np.arctan(k), rtol=1e-5)
    # The normal leans downhill: (-k, 0, 1) / sqrt(1 + k^2) and its (0, -k, 1) twin.
    np.testing.assert_allclose(ns[:, axis], -k / np.sqrt(1 + k * k), rtol=1e-5)
    # Lit from straight above, the diffuse cosine drops by the analytic 1/sqrt(1 + k^2).
    np.testing.assert_allclose(ns @ [0, 0, 1], 1 / np.sqrt(1 + k * k), rtol=1e-5)


def test_flip_keeps_viewer_on_the_normal_side_and_poles_are_finite():
    n = Array3f(0, 0, 1)
    # A steep bump (slope 3) seen from the grazing side it faces away from.
    ns = bump_normal(n, Array3f(1, 0, 0), Array3f(0, 1, 0), Array2f(3.0, 0.0))
    wo = dr.normalize(Array3f(1.0, 0.0, 0.2))
    assert dr.dot(ns, wo)[0] < 0
    flipped = bump_normal(n, Array3f(1, 0, 0), Array3f(0, 1, 0), Array2f(3.0, 0.0), wo)
    np.testing.assert_allclose(np2(flipped)[0], np2(ns)[0] * [-1, -1, 1], atol=1e-7)
    assert dr.dot(flipped, wo)[0] > 0 and light_mask(n, flipped, wo)[0]
    # Sphere poles: Mitsuba's dp/du = 0, dp/dv = pi r (1, 0, 0); no NaN without a gradient.
    r = 2.0
    du, dv = sphere_dpdu_dpdv(Array3f(0, 0, Float([r, -r])), r)
    np.testing.assert_allclose(np2(du), 0, atol=0)
    np.testing.assert_allclose(np2(dv), [[np.pi * r, 0, 0]] * 2, rtol=1e-7)
    pole = bump_normal(Array3f(0, 0, 1), du, dv, Array2f(0.0, 0.5))
    assert np.all(np.isfinite(np2(pole)))


# ---- dp/du, dp/dv against finite differences ----


def sphere_p(u, v, r=1.7):
    th, ph = np.pi * v, 2 * np.pi * u
    return r * np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], 1)


def cyl_side_p(u, v, r=0.8, h=2.5):
    ph = 2 * np.pi * u
    return np.stack([r * np.cos(ph), r * np.sin(ph), h * (v - 0.5)], 1)


def cap_p(u, v, r=0.8, h=2.5, z=1.0):
    return np.stack([2 * r * (u - 0.5), 2 * r * (v - 0.5), z * h / 2 + 0 * u], 1)


CASES = {
    "sphere": (sphere_p, lambda p: sphere_dpdu_dpdv(p, 1.7)),
    "plane": (lambda u, v: np.stack([u, v, 0 * u], 1), plane_dpdu_dpdv),
    "cylinder side": (cyl_side_p, lambda p: cylinder_dpdu_dpdv(p, 0.8, 2.5, UInt32(SIDE))),
    "top cap": (cap_p, lambda p: cylinder_dpdu_dpdv(p, 0.8, 2.5, UInt32(TOP))),
    "bottom cap": (lambda u, v: cap_p(u, v, z=-1.0),
                   lambda p: cylinder_dpdu_dpdv(p, 0.8, 2.5, UInt32(BOTTOM))),
}


@pytest.mark.parametrize("name", CASES)
def test_dpdu_dpdv_match_finite_differences(name):
    param, deriv = CASES[name]
    rng = np.random.default_rng(RNG_SEED)
    u, v = rng.uniform(0.02, 0.98, 200), rng.uniform(0.02, 0.98, 200)
    e = 1e-6
    fd_u = (param(u + e, v) - param(u - e, v)) / (2 * e)
    fd_v = (param(u, v + e) - param(u, v - e)) / (2 * e)
    du, dv = deriv(v3(param(u, v)))
    scale = np.abs(fd_u).max() + np.abs(fd_v).max()
    np.testing.assert_allclose(np2(du), fd_u, atol=2e-6 * scale)
    np.testing.assert_allclose(np2(dv), fd_v, atol=2e-6 * scale)
    if name == "sphere":  # the round trip through rtref's own sphere UV
        uv = np2(_sphere_uv(v3(param(u, v)), Float(1.7)))
        np.testing.assert_allclose(uv, np.stack([u, v], 1), atol=1e-5)


# ---- Agreement with Mitsuba 3 (bitmap texture, bumpmap BSDF) ----


@pytest.fixture(scope="module")
def mi():
    mi = pytest.importorskip("mitsuba")  # after rtref, which chose a working libLLVM
    mi.set_variant("llvm_ad_rgb")
    return mi


def mitsuba_to_uv(scale, offset, shape_uv=None) -> np.ndarray:
    """rtref's (s, t) as Mitsuba's texture uv (s, 1 - t), after ``shape_uv`` (the
    Mitsuba shape's uv -> rtref's (u, v)), as a 3x3 affine matrix."""
    tex = np.array([[scale[0], 0, offset[0]], [0, -scale[1], 1 - offset[1]], [0, 0, 1]])
    return (tex @ (np.eye(3) if shape_uv is None else shape_uv)).astype(np.float32)


def bitmap(mi, pixels, to_uv):
    return {"type": "bitmap", "data": mi.TensorXf(pixels), "raw": True,
            "filter_type": "bilinear", "wrap_mode": "repeat",
            "to_uv": mi.ScalarTransform3f(to_uv)}


def away_from_texel_edges(tex: ImageTexture, uv: np.ndarray, margin=1e-3) -> np.ndarray:
    """Lanes whose pixel coordinate is ``margin`` texels from a cell edge: there the
    bilinear gradient jumps, and float rounding may pick either side."""
    st = uv * np2(tex.scale)[0] + np2(tex.offset)[0]
    p = st * [tex.width_px, tex.height_px] - 0.5
    return np.all(np.abs(p - np.round(p)) > margin, axis=1)


def test_lookup_and_grey_gradient_agree_with_mitsuba_bitmap(mi, image):
    rng = np.random.default_rng(RNG_SEED)
    scale, offset = (2.5, -1.5), (0.3, 0.8)
    tex = ImageTexture(image, scale, offset)
    mtex = mi.load_dict(bitmap(mi, image, mitsuba_to_uv(scale, offset)))
    uv = rng.uniform(-2, 2, (4000, 2))
    si = dr.zeros(mi.SurfaceInteraction3f, len(uv))
    si.uv = mi.Point2f(uv[:, 0], uv[:, 1])
    np.testing.assert_allclose(np2(tex.lookup(v2(uv))), np2(mtex.eval(si)), atol=2e-6)
    np.testing.assert_allclose(np2(tex.grey(v2(uv))), np2(mtex.eval_1(si)), atol=2e-6)
    ok = away_from_texel_edges(tex, uv)
    assert ok.mean() > 0.99
    np.testing.assert_allclose(np2(tex.grey_grad(v2(uv)))[ok],
                               np2(mtex.eval_1_grad(si))[ok], rtol=1e-4, atol=1e-4)


def to_world(R, pos, S, z_shift=0.0) -> np.ndarray:
    """4x4 float32 ``T(pos) R S T(0, 0, z_shift)``."""
    m = np.eye(4)
    m[:3, :3] = R @ S
    m[:3, 3] = pos + R @ S @ [0, 0, z_shift]
    return m.astype(np.float32)


def shape_case(name, R, pos):
    """The Mitsuba shape, its uv -> rtref's (u, v) (3x3 affine), and rtref's local maths
    (p -> uv, outward n, dp/du, dp/dv). Sphere r = 1.3; the plane as a rectangle of
    half-size 4; cylinder r = 0.9, h = 2.2 (Mitsuba's local z runs over [0, 1]); its top
    cap as a rectangle of half-size r at z = h/2 (rtref's cap UV is affine, as is the
    rectangle's; Mitsuba's disk is polar)."""
    r, h, S, eye = 0.9, 2.2, 4.0, np.eye(3)
    up = np.array([0, 0, 1.0])
    if name == "sphere":
        return ({"type": "sphere", "to_world": to_world(R, pos, 1.3 * eye)}, eye,
                lambda p: (np2(_sphere_uv(v3(p), Float(1.3))), p / 1.3,
                           sphere_dpdu_dpdv(v3(p), 1.3)))
    if name == "plane":
        return ({"type": "rectangle", "to_world": to_world(R, pos, S * eye)},
                np.array([[2 * S, 0, -S], [0, 2 * S, -S], [0, 0, 1]]),
                lambda p: (p[:, :2], up + 0 * p, plane_dpdu_dpdv(v3(p))))
    if name == "cylinder side":
        def local(p):
            phi = np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * np.pi)
            return (np.c_[phi / (2 * np.pi), p[:, 2] / h + 0.5], np.c_[p[:, :2] / r, 0 * phi],
                    cylinder_dpdu_dpdv(v3(p), r, h, UInt32(SIDE)))
        return ({"type": "cylinder", "to_world": to_world(R, pos, np.diag([r, r, h]), -0.5)},
                eye, local)
    return ({"type": "rectangle", "to_world": to_world(R, pos, r * eye, h / 2 / r)}, eye,
            lambda p: (p[:, :2] / (2 * r) + 0.5, up + 0 * p,
                       cylinder_dpdu_dpdv(v3(p), r, h, UInt32(TOP))))


@pytest.mark.parametrize("name", ["sphere", "plane", "cylinder side", "top cap"])
def test_bump_normal_agrees_with_mitsuba_bumpmap(mi, name):
    """Rays from outside hit a Mitsuba shape; a ``bumpmap`` around a perfect mirror
    reflects the ray about Mitsuba's shading normal, so it is ``normalize(wo + wr)``.
    rtref's normal at the same hit points (its own UV, normal and dp/du, dp/dv, rotated)
    must match, and so must the set of valid reflections (:func:`light_mask`)."""
    rng = np.random.default_rng(RNG_SEED)
    pixels = np.dstack([read_image("scenes/textures/bumps.png")[..., 0]] * 3)
    height, scale, offset = 0.04, (3.0, 2.0), (0.1, 0.6)
    R, pos = Transform(rotate=(0.1, -0.07, 0.3)).rotation_matrix(), np.array([0.5, -1, 2])
    shape, shape_uv, local = shape_case(name, R, pos)
    shape["to_world"] = mi.ScalarTransform4f(shape["to_world"])
    scene = mi.load_dict({"type": "scene", "s": shape})
    bsdf = mi.load_dict({
        "type": "bumpmap", "scale": height, "use_shadowing_function": False,
        "tex": bitmap(mi, pixels, mitsuba_to_uv(scale, offset, shape_uv)),
        "bsdf": {"type": "conductor", "material": "none"}})
    # ---- Rays from random directions toward points of the shape's local z = 0 ----
    n_rays = 3000
    d_out = rng.normal(size=(n_rays, 3))
    target = rng.uniform(-0.8, 0.8, (n_rays, 3)) * [1, 1, 0]
    if name in ("plane", "top cap"):  # from above
        d_out[:, 2] = np.abs(d_out[:, 2]) + 0.2
        target *= [4, 4, 1] if name == "plane" else 1
        target[:, 2] = 1.1 if name == "top cap" else 0
    d_out /= np.linalg.norm(d_out, axis=1, keepdims=True)
    if name == "sphere":  # hit at n . wo = c in [0.005, 0.4]: many near-grazing views
        side = np.cross(d_out, rng.normal(size=(n_rays, 3)))
        c = rng.uniform(0.005, 0.4, (n_rays, 1))
        target = side / np.linalg.norm(side, axis=1, keepdims=True) * 1.3 * np.sqrt(1 - c * c)
    o, d = (target + 8 * d_out) @ R.T + pos, -(d_out @ R.T)
    si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*o.T), mi.Vector3f(*d.T)))
    bs, weight = bsdf.sample(mi.BSDFContext(), si, 0.5, mi.Point2f(0.5, 0.5))
    wr = np2(si.to_world(bs.wo))
    valid_m = np.asarray(weight)[0] > 0
    ns_m = (wr - d) / np.linalg.norm(wr - d, axis=1, keepdims=True)
    # ---- rtref at the same hit points ----
    uv, n_l, (du_l, dv_l) = local((np2(si.p) - pos) @ R)
    uv_m = (np.c_[np2(si.uv), np.ones(n_rays)] @ shape_uv.T)[:, :2]
    hit = np.asarray(si.is_valid())
    np.testing.assert_allclose(uv_m[hit], uv[hit], atol=2e-5)  # the stated UV mapping
    tex = ImageTexture(pixels, scale, offset, grey=True)
    n, du, dv = (v3(a @ R.T) for a in (n_l, np2(du_l), np2(dv_l)))
    wo = v3(-d)
    ns = shading_normal(tex, height, v2(uv), n, du, dv, wo)
    flipped = np.any(np2(ns) != np2(shading_normal(tex, height, v2(uv), n, du, dv)), axis=1)
    # Front hits (a conductor is one-sided; rtref turns n toward the viewer), away from
    # texel edges, grazing reflections and (sphere) the poles, where dp/du -> 0 amplifies
    # rounding.
    ok = (hit & away_from_texel_edges(tex, uv) & (np.sum(np2(n) * np2(wo), 1) > 0)
          & (np.abs(np.sum(np2(n) * wr, 1)) > 1e-3)
          & ((name != "sphere") | (np.abs(n_l[:, 2]) < 0.98)))
    assert ok.sum() > 0.4 * n_rays
    assert np.array_equal(np.asarray(light_mask(n, ns, v3(wr)))[ok], valid_m[ok])
    ok &= valid_m
    assert (flipped & ok).sum() > 5  # the flip_invalid_normals branch is exercised
    tilt = np.degrees(np.arccos(np.clip(np.sum(np2(ns) * np2(n), 1), -1, 1)))
    assert np.median(tilt[ok]) > 2.0  # the bumps matter
    # |a - b| is the angle in radians (arccos of a float32 dot near 1 is not accurate).
    # The formula alone, at Mitsuba's uv (float32 rounding only) ...
    ns_at_m = np2(shading_normal(tex, height, v2(uv_m), n, du, dv, wo))
    assert np.linalg.norm(ns_at_m - ns_m, axis=1)[ok].max() < 1e-4
    # ... and end to end, at rtref's own uv of the hit point.
    assert np.linalg.norm(np2(ns) - ns_m, axis=1)[ok].max() < 2e-4


def test_masks_and_shadowing_agree_with_mitsuba_diffuse(mi):
    """``bumpmap(diffuse)`` on a plane, lit from random directions: Mitsuba's value is
    ``(n_s . wi) / pi`` times :func:`light_mask` times :func:`shadow_terminator`."""
    rng = np.random.default_rng(RNG_SEED)
    pixels = np.dstack([read_image("scenes/textures/bumps.png")[..., 0]] * 3)
    n_l = 2000
    uv = rng.uniform(0, 1, (n_l, 2))
    wo = np.c_[rng.normal(size=(n_l, 2)) * 0.5, np.ones(n_l)]
    wi = rng.normal(size=(n_l, 3))
    wo, wi = (a / np.linalg.norm(a, axis=1, keepdims=True) for a in (wo, wi))
    si = dr.zeros(mi.SurfaceInteraction3f, n_l)
    si.uv = mi.Point2f(*uv.T)
    si.n = mi.Normal3f(0, 0, 1)
    si.sh_frame = mi.Frame3f(si.n)
    si.dp_du, si.dp_dv = mi.Vector3f(1, 0, 0), mi.Vector3f(0, 1, 0)
    si.wi = si.to_local(mi.Vector3f(*wo.T))
    tex = ImageTexture(pixels, grey=True)
    n = Array3f(0, 0, 1)
    du, dv = plane_dpdu_dpdv(v3(wo))
    ns = shading_normal(tex, 0.01, v2(uv), n, du, dv, v3(wo))
    base = np.maximum(np.sum(np2(ns) * wi, 1), 0) / np.pi * np.asarray(light_mask(n, ns,
                                                                                    v3(wi)))
    ok = away_from_texel_edges(tex, uv)
    for shadowing in (False, True):
        bsdf = mi.load_dict({"type": "bumpmap", "scale": 0.01,
                             "use_shadowing_function": shadowing,
                             "tex": bitmap(mi, pixels, mitsuba_to_uv((1, 1), (0, 0))),
                             "bsdf": {"type": "diffuse", "reflectance": 1.0}})
        want = np2(bsdf.eval(mi.BSDFContext(), si, si.to_local(mi.Vector3f(*wi.T))))[:, 0]
        got = base * (np2(shadow_terminator(n, ns, v3(wi))) if shadowing else 1)
        assert np.mean(got[ok] > 0) > 0.3
        np.testing.assert_allclose(got[ok], want[ok], atol=2e-5)
