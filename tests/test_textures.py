"""Image textures and bump maps: texel conventions, analytic bumps, surface derivatives
(agreement with Mitsuba 3: ``test_textures_mitsuba.py``).

Conventions under test (``rtref.materials.texture``): texel (i, j) of an H x W image (row
i from the top) is centred at ``s = (j + 0.5) / W``, ``t = 1 - (i + 0.5) / H``; repeat
wrapping; bilinear between centres; Mitsuba's ``bitmap`` agrees at ``uv = (s, 1 - t)``.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from helpers import np2, v2, v3
from rtref.core.backend import Array2f, Array3f, Float, TensorXf, UInt32, dr
from rtref.geometry.derivatives import BOTTOM, SIDE, TOP
from rtref.geometry.quadrics import _sphere_uv
from rtref.io.images import read_image, srgb_decode
from rtref.materials.bump import (
    bump_normal,
    cylinder_dpdu_dpdv,
    light_mask,
    plane_dpdu_dpdv,
    shading_normal,
    sphere_dpdu_dpdv,
)
from rtref.materials.texture import LUMINANCE, ImageTexture, as_rgb
from rtref.scene.surface import BumpMap, ImageMap

RNG_SEED = 4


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
    from rtref.core.backend import Texture2f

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
