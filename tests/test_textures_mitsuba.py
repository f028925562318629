"""Image textures and bump maps against Mitsuba 3: its ``bitmap`` texture (values and
grey gradients) and its ``bumpmap`` BSDF (shading normals, light masks), at the same
points, for the conventions of ``rtref.materials.texture`` and ``rtref.materials.bump``.
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import np2, v2, v3
from rtref.core.backend import Array3f, Float, UInt32, dr
from rtref.geometry.derivatives import SIDE, TOP
from rtref.geometry.quadrics import _sphere_uv
from rtref.io.images import read_image
from rtref.materials.bump import (
    cylinder_dpdu_dpdv,
    light_mask,
    plane_dpdu_dpdv,
    shading_normal,
    shadow_terminator,
    sphere_dpdu_dpdv,
)
from rtref.materials.texture import ImageTexture
from rtref.scene.description import Transform

RNG_SEED = 4


@pytest.fixture
def image() -> np.ndarray:
    return np.random.default_rng(RNG_SEED).random((4, 5, 3), dtype=np.float32)


# ---- Agreement with Mitsuba 3 (bitmap texture, bumpmap BSDF) ----


@pytest.fixture(scope="module")
def mi():
    import mitsuba as mi  # after rtref, which chose a working libLLVM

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
