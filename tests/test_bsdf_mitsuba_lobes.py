"""Mitsuba's conductor, plastic and thindielectric as rtref lobes (rtref.materials.mitsuba_lobes)
against closed forms: the Fresnel terms against numpy of Mitsuba's formulas (and Mitsuba's
own functions), plastic's value against Mitsuba's ``plastic`` BSDF, its sampling against
its density (chi-square), its directional albedo in a white furnace against a quadrature
and against Mitsuba's sampled albedo; renders whose images are closed forms (Whitted,
path, photon mapping), light path types, the reader's refusals and the converter.
The renders on Mitsuba files are in tests/test_bsdf_mitsuba_render.py.

What would make each fail is said in its docstring."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import at, render_np, scene_of
from rtref.core.backend import Array2f, Array3f, Color3f, Float, UInt32, dr
from rtref.materials import mitsuba_lobes
from rtref.materials.bsdf import SurfaceBSDF
from rtref.scene.description import Sphere
from rtref.scene.meshes import mesh_from_arrays
from rtref.scene.mitsuba_materials import Conductor, Plastic
from rtref.scene.surface import Surface

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)

mi.set_variant("llvm_ad_rgb")
from mitsuba import chi2  # noqa: E402

GOLD = ((0.143036, 0.375307, 1.44205), (3.983, 2.38556, 1.60336))  # Mitsuba's "Au", RGB
N = Array3f(0, 0, 1)


# ---- numpy of Mitsuba's formulas (fresnel.h), float64 ----

def np_fresnel(c, eta):
    """Mitsuba's ``fresnel`` for light from outside (c >= 0)."""
    c = np.asarray(c, np.float64)
    ct2 = 1.0 - (1.0 - c * c) / (eta * eta)
    ct = np.sqrt(np.maximum(ct2, 0.0))
    a_s = (c - eta * ct) / (c + eta * ct)
    a_p = (ct - eta * c) / (ct + eta * c)
    return np.where(ct2 <= 0, 1.0, 0.5 * (a_s * a_s + a_p * a_p))


def np_fresnel_conductor(c, eta, k):
    c = np.asarray(c, np.float64)[:, None]
    eta, k = np.asarray(eta, np.float64), np.asarray(k, np.float64)
    c2, s2 = c * c, 1.0 - c * c
    t1 = eta * eta - k * k - s2
    a2b2 = np.sqrt(t1 * t1 + 4.0 * k * k * eta * eta)
    a = np.sqrt(0.5 * (a2b2 + t1))
    r_s = (a2b2 + c2 - 2 * c * a) / (a2b2 + c2 + 2 * c * a)
    r_p = r_s * (a2b2 * c2 + s2 * s2 - 2 * c * a * s2) / (a2b2 * c2 + s2 * s2 + 2 * c * a * s2)
    return 0.5 * (r_s + r_p)


def np_f_bar(eta, n=20000):
    """The hemispherical average ``2 int_0^1 F(mu) mu d mu`` (midpoint rule)."""
    mu = (np.arange(n) + 0.5) / n
    return float(2.0 * np.mean(np_fresnel(mu, eta) * mu))


def rgb_np(c: Color3f) -> np.ndarray:
    return np.stack([np.asarray(c[i], np.float64) for i in range(3)], -1)


# ---- Device materials, built as a scene builds them ----

def device(surface: Surface):
    """The BSDF and the material row of ``surface`` as the kernels see them."""
    from rtref.device.scene import build

    dev = build(scene_of(Sphere(radius=1, transform=at(3, 0, 0), surface=surface),
                         background=(1, 1, 1)), 4, 4)
    return SurfaceBSDF(dev.effects), dev.materials.at(UInt32(0), True, dev.effects), dev


def plastic_surface(diffuse=(0.8, 0.3, 0.1), specular=(1.0, 1.0, 1.0), eta=1.5,
                    nonlinear=False, kd=0.0):
    return Surface(color=(0.5, 0.5, 0.5), kp=1.0 - kd,
                   plastic=Plastic(diffuse, specular, eta, nonlinear))


def mi_plastic(diffuse, specular, eta, nonlinear):
    return mi.load_dict({"type": "plastic", "int_ior": eta, "ext_ior": 1.0,
                         "nonlinear": nonlinear,
                         "diffuse_reflectance": {"type": "rgb", "value": list(diffuse)},
                         "specular_reflectance": {"type": "rgb", "value": list(specular)}})


def directions(theta_deg):
    t = np.radians(np.asarray(theta_deg, np.float64))
    return np.stack([np.sin(t), np.zeros_like(t), np.cos(t)], -1)


def v3(a):
    a = np.asarray(a, np.float32)
    return Array3f(*(Float(np.ascontiguousarray(a[:, i])) for i in range(3)))


# ---- Fresnel terms ----

def test_conductor_fresnel_is_mitsubas_formula_and_function():
    """Gold's reflectance at 0-90 degrees against numpy of Mitsuba's formula (float64) and
    Mitsuba's ``fresnel_conductor``. Fails if a term of the formula is wrong (a sign,
    ``k^2`` for ``eta k``) or the channels are mixed up."""
    c = np.linspace(0.0, 1.0, 41)
    got = rgb_np(mitsuba_lobes.fresnel_conductor(Float(c.astype(np.float32)),
                                                 Color3f(*GOLD[0]), Color3f(*GOLD[1])))
    want = np_fresnel_conductor(c, *GOLD)
    assert np.allclose(got, want, rtol=2e-5, atol=1e-6)
    for ch in range(3):
        m = mi.fresnel_conductor(mi.Float(c.astype(np.float32)),
                                 mi.Complex2f(GOLD[0][ch], GOLD[1][ch]))
        assert np.allclose(got[:, ch], np.asarray(m), rtol=1e-5, atol=1e-6)
    # gold: red reflects most at normal incidence, every channel rises to 1 at grazing
    assert got[-1, 0] > got[-1, 1] > got[-1, 2] and np.allclose(got[0], 1.0, atol=1e-6)


def test_perfect_mirror_rows_reflect_exactly_one():
    """``eta`` 0, ``k`` 1 (a plain mirror in a scene with conductors) gives 1 bit for bit
    at every angle: otherwise a plain mirror would change when a conductor joins it."""
    c = Float(np.linspace(0.0, 1.0, 1001).astype(np.float32))
    F = rgb_np(mitsuba_lobes.fresnel_conductor(c, Color3f(0.0), Color3f(1.0)))
    assert np.all(F == 1.0)


def test_fresnel_diffuse_reflectance_is_mitsubas():
    """Fails if a coefficient of either fit, or the branch at eta = 1, is wrong (a change
    in a coefficient's last digit moves the value by 1e-5 or more). Tolerance: Mitsuba
    sums terms up to 8 in magnitude in float32, rtref in float64 (3e-6 absolute)."""
    for eta in (0.5, 1 / 1.49, 0.99, 1.0, 1.33, 1.5, 2.4, 4.0):
        assert mitsuba_lobes.fresnel_diffuse_reflectance(eta) == pytest.approx(
            float(mi.fresnel_diffuse_reflectance(mi.Float(eta))[0]), rel=2e-6, abs=3e-6)


def test_thin_reflectance_is_the_slab_sum():
    """``R' = R + (1 - R)^2 R / (1 - R^2)`` with R of numpy's Fresnel, from either side.
    Fails with R in place of R' (no internal reflections) or a signed cosine."""
    c = np.linspace(0.02, 1.0, 50)
    R = np_fresnel(c, 1.5)
    want = R + (1 - R) ** 2 * R / (1 - R * R)
    for sign in (1.0, -1.0):
        got = np.asarray(mitsuba_lobes.thin_reflectance(Float((sign * c).astype(np.float32)),
                                                        Float(1.5)))
        assert np.allclose(got, want, rtol=1e-5, atol=1e-7)


# ---- The lobes through SurfaceBSDF ----

def test_conductor_mirror_sample_weight_is_tint_times_fresnel():
    """The mirror lobe's sample: the mirror direction, weight ``specular F_c(cos)`` per
    channel, a delta. Fails without the tint or the Fresnel factor."""
    tint = (0.9, 0.7, 0.5)
    bsdf, m, _ = device(Surface(kr=1.0, conductor=Conductor(GOLD[0], GOLD[1], tint)))
    wi = directions(np.linspace(0, 89, 30))
    n = len(wi)
    bs = bsdf.sample(m, N, v3(wi), Float(np.full(n, 0.5, np.float32)),
                     Array2f(Float(np.zeros(n, np.float32)), Float(np.zeros(n, np.float32))))
    assert np.all(np.asarray(bs.delta)) and np.all(np.asarray(bs.valid))
    want = np.asarray(tint) * np_fresnel_conductor(wi[:, 2], *GOLD)
    assert np.allclose(rgb_np(bs.weight), want, rtol=2e-5, atol=1e-6)
    wo = np.stack([np.asarray(bs.wo[i]) for i in range(3)], -1)
    assert np.allclose(wo, wi * [-1, -1, 1], atol=1e-6)


def test_thin_dielectric_reflects_r_prime_and_passes_the_rest_straight():
    """u1 uniform: the share reflected is R' (to the sampling's resolution), the rest
    leaves along ``-wi`` exactly, every weight is 1 and the medium is unchanged. Fails
    with R for R', a refracted direction, or an eta recorded for the crossing."""
    bsdf, m, _ = device(Surface(kh=1.0, thin_eta=1.5))
    n = 200_000
    u = (np.arange(n) + 0.5) / n
    for theta in (0.0, 50.0, 80.0):
        wi = np.repeat(directions([theta]), n, 0)
        bs = bsdf.sample(m, N, v3(wi), Float(u.astype(np.float32)),
                         Array2f(Float(np.zeros(n, np.float32)), Float(np.zeros(n, np.float32))))
        wo = np.stack([np.asarray(bs.wo[i]) for i in range(3)], -1)
        refl = wo[:, 2] > 0
        R = np_fresnel(np.cos(np.radians(theta)), 1.5)
        assert refl.mean() == pytest.approx(R + (1 - R) ** 2 * R / (1 - R * R), abs=2e-5)
        assert np.all(wo[~refl] == -wi[~refl].astype(np.float32))
        assert np.all(rgb_np(bs.weight) == 1.0) and np.all(np.asarray(bs.eta) == 1.0)
        assert np.all(np.asarray(bs.delta))


PLASTICS = [((0.8, 0.3, 0.1), (1.0, 1.0, 1.0), 1.49, False),
            ((0.1, 0.3, 0.9), (0.8, 0.9, 1.0), 1.9, True),
            ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0), 1.3, True)]


@pytest.mark.parametrize("params", PLASTICS)
def test_plastic_value_is_mitsubas(params):
    """``f cos`` of the smooth part against Mitsuba's ``plastic`` eval on a grid of
    directions (front side). Fails if ``nonlinear``, ``1 / eta^2``, Fdr or either
    ``1 - F`` factor is wrong or missing."""
    diffuse, specular, eta, nonlinear = params
    bsdf, m, _ = device(plastic_surface(diffuse, specular, eta, nonlinear))
    ti, to = np.meshgrid(np.linspace(0, 88, 12), np.linspace(0, 88, 12))
    wi = directions(ti.ravel())
    phi = np.radians(np.linspace(0, 300, ti.size))
    wo = directions(to.ravel())
    wo = np.stack([wo[:, 0] * np.cos(phi), wo[:, 0] * np.sin(phi), wo[:, 2]], -1)
    got = rgb_np(bsdf.eval(m, N, v3(wi), v3(wo)))
    b = mi_plastic(diffuse, specular, eta, nonlinear)
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*(wi.T.astype(np.float32)))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    want = np.asarray(b.eval(mi.BSDFContext(), si, mi.Vector3f(*(wo.T.astype(np.float32)))))
    want = want.T if want.shape[0] == 3 else want
    assert np.allclose(got, want, rtol=3e-5, atol=1e-7)
    # and with numpy of the formula
    Fi, Fo = np_fresnel(wi[:, 2], eta), np_fresnel(wo[:, 2], eta)
    fdr = float(mi.fresnel_diffuse_reflectance(mi.Float(1 / eta))[0])
    d = np.asarray(diffuse)
    D = d / (1 - (d * fdr if nonlinear else fdr)) / eta ** 2
    assert np.allclose(got, D * ((1 - Fi) * (1 - Fo) * wo[:, 2] / np.pi)[:, None],
                       rtol=3e-5, atol=1e-7)


@pytest.mark.parametrize("theta", [0.0, 45.0, 80.0])
@pytest.mark.parametrize("kd", [0.0, 0.4])
def test_plastic_sampling_matches_its_density_chi2(theta, kd):
    """Mitsuba's chi-square test at 1% (fixed seed) of the smooth samples against
    ``bsdf.pdf``, plastic alone and mixed with a diffuse lobe. Fails if the plastic's
    range on u1 or its density share ``k_p (1 - w)`` is wrong."""
    bsdf, m, _ = device(plastic_surface(kd=kd))
    t = math.radians(theta)
    test = smooth_sampling_chi2(bsdf, m, Array3f(math.sin(t), 0, math.cos(t)))
    assert test.run(), test.messages


def smooth_sampling_chi2(bsdf, m, wi):
    """Mitsuba's chi-square test (fixed seed) of ``bsdf``'s smooth samples from ``wi``
    (about the normal ``N``) against its ``pdf``; call ``run()``."""
    def sample(s):
        bs = bsdf.sample(m, N, wi, s[0], Array2f(s[1], s[2]))
        return mi.Vector3f(bs.wo), mi.Float(dr.select(bs.valid & ~bs.delta, 1.0, 0.0))

    def pdf(wo):
        return mi.Float(bsdf.pdf(m, N, wi, Array3f(wo)))

    return chi2.ChiSquareTest(domain=chi2.SphericalDomain(), sample_func=sample,
                              pdf_func=pdf, sample_dim=3, sample_count=300_000, seed=7,
                              res=101, ires=8)


def _albedo_rtref(surface, theta, n=400_000, seed=3):
    bsdf, m, _ = device(surface)
    rng = np.random.default_rng(seed)
    u = rng.random((3, n)).astype(np.float32)
    wi = np.repeat(directions([theta]), n, 0)
    bs = bsdf.sample(m, N, v3(wi), Float(u[0]), Array2f(Float(u[1]), Float(u[2])))
    w = np.where(np.asarray(bs.valid)[:, None], rgb_np(bs.weight), 0.0)
    return w.mean(0), w.std(0) / math.sqrt(n)


def _albedo_mitsuba(params, theta, n=400_000, seed=4):
    b = mi_plastic(*params)
    rng = np.random.default_rng(seed)
    u = rng.random((3, n)).astype(np.float32)
    si = mi.SurfaceInteraction3f()
    w0 = directions([theta])[0]
    si.wi = mi.Vector3f(*(np.repeat(w0[:, None], n, 1).astype(np.float32)))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    _, w = b.sample(mi.BSDFContext(), si, mi.Float(u[0]), mi.Point2f(u[1], u[2]))
    w = np.asarray(w)
    w = w.T if w.shape[0] == 3 else w
    return w.mean(0), w.std(0) / math.sqrt(n)


@pytest.mark.parametrize("params", PLASTICS)
@pytest.mark.parametrize("theta", [0.0, 60.0, 85.0])
def test_plastic_furnace_albedo_is_mitsubas_and_at_most_one(params, theta):
    """The directional albedo (mean sample weight: what a white furnace returns after one
    bounce) against ``F_i s + (1 - F_i) D (1 - F_bar)``, ``F_bar`` the quadrature of
    numpy's Fresnel, and against Mitsuba's own sampled albedo, within 5 standard errors
    (fixed seeds). Fails if the coat's weight is not divided by its sampling share, the
    smooth part's by its density, or a lobe is lost.

    Energy: with the exact ``F_bar`` of the interior in place of Mitsuba's fit ``Fdr`` a
    white base returns exactly 1 (``1 - F_bar_ext = eta^2 (1 - F_bar_int)``); Mitsuba's
    fit makes its white plastic return up to ``(1 - F_i) (1 - F_bar_int) / (1 - Fdr)``
    more (+0.07% at eta 1.3, +0.12% at 1.49), and rtref, being Mitsuba's model, does
    too: the bound below is 1 plus that excess, and every albedo stays under it."""
    diffuse, specular, eta, nonlinear = params
    mean, se = _albedo_rtref(plastic_surface(*params), theta)
    c = math.cos(math.radians(theta))
    Fi = float(np_fresnel(c, eta))
    fdr = float(mi.fresnel_diffuse_reflectance(mi.Float(1 / eta))[0])
    d = np.asarray(diffuse)
    D = d / (1 - (d * fdr if nonlinear else fdr)) / eta ** 2
    want = Fi * np.asarray(specular) + (1 - Fi) * D * (1 - np_f_bar(eta))
    assert np.all(np.abs(mean - want) <= 5 * se + 1e-6), (mean, want, se)
    m_mean, m_se = _albedo_mitsuba(params, theta)
    assert np.all(np.abs(mean - m_mean) <= 5 * np.hypot(se, m_se) + 1e-6), (mean, m_mean)
    f_int = np_f_bar(1 / eta)
    excess = (1 - f_int) / (1 - fdr) - 1  # Mitsuba's fit against the quadrature
    if diffuse == (1.0, 1.0, 1.0):
        assert want == pytest.approx(np.full(3, Fi + (1 - Fi) * (1 + excess)), rel=1e-6)
    assert np.all(mean <= 1 + (1 - Fi) * max(excess, 0.0) + 5 * se)


def test_plastic_lobes_are_typed_for_light_path_expressions():
    """The smooth part is a D lobe (its value kept by the D mask, dropped by the G one)."""
    bsdf, m, _ = device(plastic_surface())
    wi, wo = Array3f(0.3, 0, 0.9539392), Array3f(-0.2, 0.1, 0.9746794)
    whole = rgb_np(bsdf.eval(m, N, wi, wo))
    assert np.all(whole > 0)
    assert np.array_equal(rgb_np(bsdf.eval(m, N, wi, wo, lobes=(True, False))), whole)
    assert np.all(rgb_np(bsdf.eval(m, N, wi, wo, lobes=(False, True))) == 0)


# ---- Renders whose images are closed forms ----

W, H = 33, 25


def pixel_rays(fov=45.0):
    """Unit directions through the pixel centres of the default camera (at the origin,
    looking along +x, +z up: rtref.device.camera's convention)."""
    scale = 2 * math.tan(math.radians(fov) / 2) / W
    ys, xs = np.mgrid[0:H, 0:W]
    d = np.stack([np.ones_like(xs, float), (0.5 * W - (xs + 0.5)) * scale,
                  (0.5 * H - (ys + 0.5)) * scale], -1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def sphere_cosines(centre=(3.0, 0.0, 0.0), radius=1.0):
    """cos(theta_i) where each pixel's ray meets the sphere (NaN: a miss)."""
    d = pixel_rays()
    c = np.asarray(centre)
    b = d @ c
    disc = b * b - (c @ c - radius * radius)
    t = b - np.sqrt(np.where(disc > 0, disc, np.nan))
    n = (t[..., None] * d - c) / radius
    return -(n * d).sum(-1)


GOLD_TINT = Surface(kr=1.0, conductor=Conductor(GOLD[0], GOLD[1], (0.9, 0.8, 1.0)))


@pytest.mark.parametrize("integrator", ["whitted", "path", "photon", "sppm"])
def test_conductor_sphere_in_a_white_world_is_its_fresnel_reflectance(integrator):
    """Every pixel on the sphere sees the white background in the mirror direction:
    ``specular F_c(cos)``, the rest 1. Whitted, the path tracer and both photon
    integrators' eye passes (the delta part of a vertex). Fails where an integrator
    treats the conductor as a white mirror (1 everywhere)."""
    s = scene_of(Sphere(radius=1, transform=at(3, 0, 0), surface=GOLD_TINT),
                 background=(1, 1, 1))
    extra = {"photons": 1000} if integrator in ("photon", "sppm") else {}
    img = render_np(s, integrator=integrator, width=W, height=H, aa="none", spp=1,
                    max_depth=4, **extra)
    c = sphere_cosines()
    hit = np.isfinite(c)
    # the silhouette's pixels are left out (their centre's ray grazes the sphere)
    inner = hit & (np.nan_to_num(c) > 0.05)
    want = np.asarray((0.9, 0.8, 1.0)) * np_fresnel_conductor(c[inner], *GOLD)
    assert np.allclose(img[inner], want, rtol=2e-4, atol=2e-5), integrator
    assert np.allclose(img[~hit], 1.0)


def thin_pane_scene(theta=0.08):
    """A thin pane (two triangles, normal along -x rotated ``theta`` turns about z) at
    x = 3 in a white world, before a black sphere that fills the view through it."""
    a = 2 * math.pi * theta
    n = np.array([-math.cos(a), math.sin(a), 0.0])
    t = np.array([math.sin(a), math.cos(a), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    c = np.array([3.0, 0.0, 0.0])
    v = np.array([c - t - z, c + t - z, c + t + z, c - t + z]) * 1.0
    pane = mesh_from_arrays(v, np.array([[0, 1, 2], [0, 2, 3]]),
                            surface=Surface(kh=1.0, thin_eta=1.5))
    back = Sphere(radius=6, transform=at(10, 0, 0), surface=Surface(color=(0, 0, 0)))
    return scene_of(pane, back, background=(1, 1, 1)), n, c, t, z


def pane_reflectance():
    _, n, c, t, z = thin_pane_scene()
    d = pixel_rays()
    s = (c @ n) / (d @ n)
    p = s[..., None] * d - c
    inside = (np.abs(p @ t) < 0.98) & (np.abs(p @ z) < 0.98)
    cos = np.abs(d @ n)
    R = np_fresnel(cos, 1.5)
    return R + (1 - R) ** 2 * R / (1 - R * R), inside


def test_thin_pane_reflects_r_prime_whitted_exactly():
    """Whitted follows both branches: the reflected one sees white, the straight one the
    black sphere, so a pane pixel is R' at its angle. Fails with R in place of R' or
    without the reflected branch (the direction of the straight one is checked by the
    sampling test above)."""
    s, *_ = thin_pane_scene()
    img = render_np(s, integrator="whitted", width=W, height=H, aa="none", max_depth=4)
    want, inside = pane_reflectance()
    assert inside.sum() > 100
    assert np.allclose(img[inside], want[inside][:, None], rtol=2e-4, atol=2e-6)


def test_thin_pane_transmits_straight_whitted():
    """Seen through the pane, a white background behind it stays exactly 1 (R' + T' = 1
    and the straight ray sees the same white): fails if the weights do not sum to one or
    the straight branch is missing."""
    s, *_ = thin_pane_scene()
    s.objects = s.objects[:1]
    img = render_np(s, integrator="whitted", width=W, height=H, aa="none", max_depth=4)
    _, inside = pane_reflectance()
    assert np.allclose(img[inside], 1.0, atol=2e-6)


def test_thin_pane_path_tracer_mean_is_r_prime():
    """The path tracer picks reflection with probability R': its mean over the pane's
    pixels is the mean of R' (binomial standard error, 5 sigma)."""
    s, *_ = thin_pane_scene()
    spp = 256
    img = render_np(s, integrator="path", width=W, height=H, aa="none", spp=spp,
                    max_depth=4, seed=5)
    want, inside = pane_reflectance()
    got = img[inside][:, 0]
    se = math.sqrt(float(np.mean(want[inside] * (1 - want[inside]))) / (spp * inside.sum()))
    assert abs(got.mean() - want[inside].mean()) < 5 * se, (got.mean(), want[inside].mean())


def plastic_ball(**kw):
    return scene_of(Sphere(radius=1, transform=at(3, 0, 0), surface=plastic_surface(**kw)),
                    background=(1, 1, 1))


def test_plastic_ball_whitted_shows_the_coat_reflection():
    """Without lights, Whitted shows only the delta part: ``specular F(cos)`` of the
    white world. Fails if the coat's weight is dropped or not Fresnel-weighted."""
    spec = (0.8, 0.9, 1.0)
    img = render_np(plastic_ball(specular=spec, eta=1.7), integrator="whitted", width=W,
                    height=H, aa="none", max_depth=3)
    c = sphere_cosines()
    inner = np.isfinite(c) & (np.nan_to_num(c) > 0.05)
    want = np.asarray(spec) * np_fresnel(c[inner], 1.7)[:, None]
    assert np.allclose(img[inner], want, rtol=2e-4, atol=2e-6)


@pytest.mark.parametrize("expr,part", [("LSE", "coat"), ("LDE", "base")])
def test_plastic_ball_furnace_classes_are_the_closed_forms(expr, part):
    """Path tracer, white world, each light path class against its closed form: ``LSE``
    the coat ``s F_i``, ``LDE`` the base ``(1 - F_i) D (1 - F_bar)``; means over the
    ball's pixels within 5 standard errors of the estimate's own spread."""
    params = dict(diffuse=(0.7, 0.5, 0.2), specular=(1.0, 1.0, 1.0), eta=1.5,
                  nonlinear=True)
    img = render_np(plastic_ball(**params), integrator="path", width=W, height=H,
                    aa="none", spp=64, max_depth=4, seed=9, paths=expr)
    c = sphere_cosines()
    inner = np.isfinite(c) & (np.nan_to_num(c) > 0.05)
    Fi = np_fresnel(c[inner], 1.5)[:, None]
    if part == "coat":
        want = Fi * np.ones(3)
    else:
        fdr = float(mi.fresnel_diffuse_reflectance(mi.Float(1 / 1.5))[0])
        d = np.asarray(params["diffuse"])
        D = d / (1 - d * fdr) / 1.5 ** 2
        want = (1 - Fi) * D * (1 - np_f_bar(1.5))
    got = img[inner]
    # per-pixel spread of the 64-sample mean, estimated from the pixels' residuals
    r = got - want
    se = r.std(0) / math.sqrt(inner.sum())
    assert np.all(np.abs(r.mean(0)) < 5 * se + 1e-4), (r.mean(0), se)


# ---- Kernels and effects ----

def test_a_scene_without_the_new_lobes_has_none_of_their_effects():
    """The flags switch the new code on (kernels are traced by flag): a plain mirror
    and dielectric scene keeps them off, each new lobe turns its own on."""
    from rtref.device.effects import analyse

    plain = scene_of(Sphere(surface=Surface(kr=0.5, kt=0.3)))
    fx = analyse(plain)
    assert not (fx.conductor or fx.plastic or fx.thin)
    assert analyse(scene_of(Sphere(surface=GOLD_TINT))).conductor
    fx = analyse(scene_of(Sphere(surface=plastic_surface())))
    assert fx.plastic and fx.specular and "plastic" in fx.describe()
    assert analyse(scene_of(Sphere(surface=Surface(kh=0.5)))).thin


def test_dielectric_and_thin_dielectric_on_one_surface_are_refused():
    from rtref.device.effects import analyse
    from rtref.scene.errors import SceneError

    with pytest.raises(SceneError, match="thin dielectric"):
        analyse(scene_of(Sphere(surface=Surface(kt=0.5, kh=0.5))))
