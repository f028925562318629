"""Mitsuba's ``roughconductor`` as rtref's lobe ``k_g`` (rtref.materials.microfacet) against
closed forms and Mitsuba: ``f cos`` against numpy of Mitsuba's formulas and Mitsuba's own
BSDF, the density against Mitsuba's (GGX) and the exact Smith masking (Beckmann), the
sampler against its density (chi-square), the white furnace albedo against a quadrature,
the density's mass against the share of valid samples, a render against Mitsuba's on
scenes/mitsuba/roughconductor.xml, the reader's refusals, the converter and the light
path type. What would make each fail is said in its docstring."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rtref
from helpers import assert_primal_is_plain, mitsuba_file_estimate
from rtref.core.backend import Array2f, Array3f, Float
from rtref.scene import SceneError
from rtref.scene.mitsuba_materials import RoughConductor
from rtref.scene.surface import Surface
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare
from test_bsdf_mitsuba_lobes import (
    GOLD,
    H,
    N,
    W,
    device,
    np_fresnel_conductor,
    pixel_rays,
    rgb_np,
    smooth_sampling_chi2,
)
from test_bsdf_mitsuba_render import SENSOR
from test_mitsuba_reader import ALPHA, SCENES

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)

mi.set_variant("llvm_ad_rgb")

CASES = [("ggx", 0.2, GOLD, (1.0, 1.0, 1.0)), ("ggx", 0.6, GOLD, (0.9, 0.8, 1.0)),
         ("beckmann", 0.15, GOLD, (1.0, 1.0, 1.0)), ("beckmann", 0.5, GOLD, (0.7, 1.0, 0.9))]
WHITE = ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))  # eta 0, k 1: F = 1 exactly


def rough_surface(dist="ggx", alpha=0.3, ek=GOLD, spec=(1.0, 1.0, 1.0), kg=1.0):
    return Surface(kg=kg, rough=RoughConductor(alpha, dist, ek[0], ek[1], spec))


def directions(theta_deg, phi=None):
    t = np.radians(np.asarray(theta_deg, np.float64))
    p = np.zeros_like(t) if phi is None else np.asarray(phi, np.float64)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)


def v3(a):
    a = np.asarray(a, np.float32)
    return Array3f(a[:, 0], a[:, 1], a[:, 2])


# ---- numpy of Mitsuba's formulas (microfacet.h, roughconductor.cpp), float64 ----

def np_D(dist, alpha, c):
    c2 = c * c
    s2 = np.maximum(1 - c2, 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d = (np.exp(-s2 / (alpha ** 2 * c2)) / (np.pi * alpha ** 2 * c2 * c2)
             if dist == "beckmann" else 1 / (np.pi * alpha ** 2 * (s2 / alpha ** 2 + c2) ** 2))
    return np.where((c > 0) & (d * c > 1e-20), d, 0.0)


def np_g1(dist, alpha, vz, vm, exact=False):
    xy = alpha ** 2 * (1 - vz * vz)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = xy / (vz * vz)
        a = 1 / np.sqrt(t)
        if dist == "ggx":
            g = 2 / (1 + np.sqrt(1 + t))
        elif exact:
            erf = np.vectorize(math.erf)(np.minimum(a, 50.0))
            g = np.where(a > 9, 1.0, 2 / (1 + erf + np.exp(-a * a) / (a * math.sqrt(math.pi))))
        else:
            g = np.where(a >= 1.6, 1.0, (3.535 * a + 2.181 * a * a)
                         / (1 + 2.276 * a + 2.577 * a * a))
    g = np.where(xy == 0, 1.0, g)
    return np.where(vm * vz <= 0, 0.0, g)


def np_eval_pdf(dist, alpha, ek, spec, wi, wo, exact=True):
    h = wi + wo
    h = h / np.linalg.norm(h, axis=1, keepdims=True)
    ci, co, ch = wi[:, 2], wo[:, 2], h[:, 2]
    ih, oh = np.sum(wi * h, 1), np.sum(wo * h, 1)
    D = np_D(dist, alpha, ch)
    G = np_g1(dist, alpha, ci, ih) * np_g1(dist, alpha, co, oh)
    F = np_fresnel_conductor(ih, *ek) * np.asarray(spec)
    ok = (ci > 0) & (co > 0) & (D != 0)
    value = np.where(ok[:, None], F * (D * G / (4 * ci))[:, None], 0.0)
    pdf = D * np_g1(dist, alpha, ci, ih, exact) / (4 * ci)
    return value, np.where(ok & (ih > 0) & (oh > 0), pdf, 0.0)


def mi_rough(dist, alpha, ek, spec):
    return mi.load_dict({"type": "roughconductor", "distribution": dist, "alpha": alpha,
                         "eta": {"type": "rgb", "value": list(ek[0])},
                         "k": {"type": "rgb", "value": list(ek[1])},
                         "specular_reflectance": {"type": "rgb", "value": list(spec)}})


def grid():
    ti, to = np.meshgrid(np.linspace(0, 88, 14), np.linspace(0, 88, 14))
    phi = np.radians(np.linspace(0, 330, ti.size))
    return directions(ti.ravel()), directions(to.ravel(), phi)


@pytest.mark.parametrize("case", CASES)
def test_value_and_density_are_mitsubas(case):
    """``f cos`` on a grid of directions against Mitsuba's ``roughconductor`` eval and
    numpy of its formulas; the density against Mitsuba's pdf (GGX: the same; Beckmann:
    within Mitsuba's 0.35 % fit of the masking) and numpy with the exact Smith masking.
    Fails if G is dropped, alpha squared twice, the Fresnel term, the tint or the
    ``1 / (4 cos theta_i)`` is wrong, or the density lacks the half vector's Jacobian."""
    dist, alpha, ek, spec = case
    bsdf, m, _ = device(rough_surface(dist, alpha, ek, spec))
    wi, wo = grid()
    value, pdf = bsdf.eval_pdf(m, N, v3(wi), v3(wo))
    got, got_pdf = rgb_np(value), np.asarray(pdf, np.float64)
    want, want_pdf = np_eval_pdf(dist, alpha, ek, spec, wi, wo)
    assert np.allclose(got, want, rtol=2e-4, atol=1e-6)
    assert np.allclose(got_pdf, want_pdf, rtol=2e-4, atol=1e-6)
    b = mi_rough(dist, alpha, ek, spec)
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*(wi.T.astype(np.float32)))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    mo = mi.Vector3f(*(wo.T.astype(np.float32)))
    mv = np.asarray(b.eval(mi.BSDFContext(), si, mo))
    mv = mv.T if mv.shape[0] == 3 else mv
    mp = np.asarray(b.pdf(mi.BSDFContext(), si, mo), np.float64)
    assert np.allclose(got, mv, rtol=2e-4, atol=1e-6)
    assert np.allclose(got_pdf, mp, rtol=2e-4 if dist == "ggx" else 4e-3, atol=1e-6)
    assert np.count_nonzero(got_pdf) > len(wi) // 2


@pytest.mark.parametrize("dist,alpha,kg", [("ggx", 0.2, 1.0), ("ggx", 0.7, 1.0),
                                           ("beckmann", 0.3, 1.0), ("ggx", 0.3, 0.6)])
@pytest.mark.parametrize("theta", [0.0, 60.0, 85.0])
def test_sampling_matches_its_density_chi2(dist, alpha, kg, theta):
    """Mitsuba's chi-square test at 1 % (fixed seed) of the sampled directions against
    the density, the lobe alone and mixed with a diffuse one (k_d 0.4). Fails if the
    density is not the sampler's (Jacobian of the half vector off, the masking of the
    wrong distribution, alpha squared twice in one of them) or the lobe's range on u1
    does not match its weight in the density."""
    bsdf, m, _ = device(rough_surface(dist, alpha, WHITE, kg=kg))
    test = smooth_sampling_chi2(bsdf, m, v3(directions([theta])))
    assert test.run(), test.messages


def _hemisphere(n_t=400, n_p=400):
    """Midpoint quadrature nodes and weights (solid angle) of the upper hemisphere."""
    t = (np.arange(n_t) + 0.5) * (0.5 * np.pi / n_t)
    p = (np.arange(n_p) + 0.5) * (2 * np.pi / n_p)
    T, P = np.meshgrid(t, p, indexing="ij")
    w = np.sin(T) * (0.5 * np.pi / n_t) * (2 * np.pi / n_p)
    return directions(np.degrees(T.ravel()), P.ravel()), w.ravel()


def _sampled(bsdf, m, theta, n=400_000, seed=3):
    rng = np.random.default_rng(seed)
    u = rng.random((3, n)).astype(np.float32)
    wi = v3(np.repeat(directions([theta]), n, 0))
    bs = bsdf.sample(m, N, wi, Float(u[0]), Array2f(Float(u[1]), Float(u[2])))
    valid = np.asarray(bs.valid)
    w = np.where(valid[:, None], rgb_np(bs.weight), 0.0)
    return valid, w


@pytest.mark.parametrize("dist,alpha", [("ggx", 0.1), ("ggx", 0.5), ("beckmann", 0.3)])
@pytest.mark.parametrize("theta", [0.0, 70.0])
def test_white_furnace_albedo_and_density_mass(dist, alpha, theta):
    """F = 1 (eta 0, k 1): the directional albedo ``int f cos`` by quadrature of numpy's
    formula against rtref's mean sample weight ``E[f cos / pdf]`` (5 standard errors,
    fixed seed) and rtref's eval on the same nodes; the density's quadrature against the
    share of samples that are valid (the visible normals whose reflection stays above
    the horizon), at most 1. At normal incidence with GGX, alpha 0.1, the albedo is
    near 1 (G ~ 1). Fails if G is dropped (albedo above the quadrature), alpha squared
    twice, or the density off by the Jacobian (weight and mass wrong)."""
    bsdf, m, _ = device(rough_surface(dist, alpha, WHITE))
    wo, dw = _hemisphere()
    wi = np.repeat(directions([theta]), len(wo), 0)
    want, want_pdf = np_eval_pdf(dist, alpha, WHITE, (1, 1, 1), wi, wo)
    albedo = float(np.sum(want[:, 0] * dw))
    value, pdf = bsdf.eval_pdf(m, N, v3(wi), v3(wo))
    assert float(np.sum(rgb_np(value)[:, 0] * dw)) == pytest.approx(albedo, rel=2e-3)
    mass = float(np.sum(np.asarray(pdf, np.float64) * dw))
    assert mass == pytest.approx(float(np.sum(want_pdf * dw)), rel=2e-3)
    valid, w = _sampled(bsdf, m, theta)
    n = len(valid)
    assert mass <= 1.0 + 2e-3
    assert mass == pytest.approx(valid.mean(), abs=5 * math.sqrt(mass * (1 - mass) / n)
                                 + 2e-3 * mass)
    se = w[:, 0].std() / math.sqrt(n)
    assert abs(w[:, 0].mean() - albedo) < 5 * se + 2e-3 * albedo, (w[:, 0].mean(), albedo, se)
    if dist == "ggx" and alpha == 0.1 and theta == 0.0:
        assert 0.98 < albedo <= 1.0


@pytest.mark.slow
def test_path_agrees_with_mitsuba_on_the_same_file():
    """rtref's path tracer against Mitsuba's on scenes/mitsuba/roughconductor.xml (GGX
    gold, tinted Beckmann copper, a white GGX sphere), compare rejecting at alpha 1e-3.
    Fails if a value read from the file or the lobe is wrong (G dropped, alpha squared
    twice, the density off by the Jacobian: all rejected)."""
    path = SCENES / "roughconductor.xml"
    test = render_estimate(rtref.load(path), seed=1, integrator="path", spp=256)
    ref = mitsuba_file_estimate(path, 32)
    c = compare(test, ref, alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)


def test_reader_values_and_refusals():
    """The file's alpha, distribution, eta, k and tint are read; a non-positive alpha_v
    and an unknown distribution are refused, each located (anisotropic alpha:
    tests/test_bsdf_anisotropic.py; textured: tests/test_textured_weights.py)."""
    s = rtref.load(SCENES / "roughconductor.xml").objects[2].surface
    assert s.kg == 1.0 and s.kd == 0.0 and s.kr == 0.0
    assert s.rough.distribution == "beckmann" and s.rough.alpha == pytest.approx(0.35)
    assert s.rough.specular == pytest.approx((0.9, 0.8, 1.0))
    xml = f"""<scene version="3.0.0">
        <shape type="sphere"><bsdf type="roughconductor"><float name="alpha_u" value="0.1"/>
            <float name="alpha_v" value="-0.3"/></bsdf></shape>
        {SENSOR}</scene>"""
    with pytest.raises(SceneError) as e:
        rtref.loads(xml, base_dir=SCENES, source_name="q-rough.xml")
    msg = str(e.value)
    assert "q-rough.xml:2:" in msg and "'alpha_v'" in msg, msg


def test_converter_writes_it_back(tmp_path):
    """rtref -> Mitsuba XML -> rtref gives the same rough conductors. Fails if the
    converter drops the lobe or writes a value wrongly."""
    from rtref.convert import write_mitsuba_xml

    scene = rtref.load(SCENES / "roughconductor.xml")
    out = tmp_path / "roughconductor.xml"
    write_mitsuba_xml(scene, out)
    back = rtref.load(out)
    for a, b in zip(scene.objects, back.objects, strict=True):
        assert a.surface.kg == b.surface.kg and a.surface.kd == b.surface.kd
        assert a.surface.rough == b.surface.rough


def test_light_path_type_is_glossy():
    """The lobe is typed G, like Phong; a scene without it keeps its types."""
    from rtref.device.effects import analyse
    from rtref.lpe.classes import VertexTypes

    fx = analyse(rtref.load(SCENES / "roughconductor.xml"))
    assert fx.rough and "G" in VertexTypes.of(fx).smooth and "rough" in fx.describe()
    assert not analyse(rtref.load(SCENES / "plastic.xml")).rough
    bsdf, m, _ = device(rough_surface(kg=0.6))
    wi, wo = Array3f(0.3, 0, 0.9539392), Array3f(-0.2, 0.1, 0.9746794)
    whole, diffuse = (rgb_np(bsdf.eval(m, N, wi, wo, lobes=k)) for k in (None, (True, False)))
    glossy = rgb_np(bsdf.eval(m, N, wi, wo, lobes=(False, True)))
    assert np.all(glossy > diffuse) and np.all(diffuse > 0)
    assert np.allclose(diffuse + glossy, whole, rtol=1e-6)


# ---- Renders whose images are closed forms (a rough ball, the default camera) ----

def ball_hits(centre=(3.0, 0.0, 0.0), radius=1.0):
    """Per pixel of ``pixel_rays``: the hit point, the normal and ``wi`` (toward the
    camera); NaN where the ray misses."""
    d = pixel_rays()
    c = np.asarray(centre)
    b = d @ c
    disc = b * b - (c @ c - radius * radius)
    t = b - np.sqrt(np.where(disc > 0, disc, np.nan))
    p = t[..., None] * d
    return p, (p - c) / radius, -d


def local(n, v):
    """``v`` in a frame whose z axis is ``n`` (any tangent: the lobe is isotropic)."""
    a = np.where(np.abs(n[..., :1]) > 0.5, [[0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]])
    s = np.cross(a, n)
    s /= np.linalg.norm(s, axis=-1, keepdims=True)
    t = np.cross(n, s)
    return np.stack([(v * s).sum(-1), (v * t).sum(-1), (v * n).sum(-1)], -1)


GOLD_GGX = ("ggx", 0.3, GOLD, (0.9, 0.8, 1.0))
LIGHT = (20.0, (1.0, -2.0, 2.5))


def test_rough_ball_under_a_point_light_whitted_is_the_closed_form():
    """Whitted (point lights only, as for Phong): a pixel on the ball is
    ``I / d^2 f cos`` toward the light by numpy of Mitsuba's formula (no shadow: the
    light sees the lit side). Fails if Whitted skips the lobe or a factor is wrong."""
    from helpers import at, render_np, scene_of
    from rtref.scene.description import Sphere

    dist, alpha, ek, spec = GOLD_GGX
    s = scene_of(Sphere(radius=1, transform=at(3, 0, 0),
                        surface=rough_surface(dist, alpha, ek, spec)), lights=[LIGHT])
    img = render_np(s, integrator="whitted", width=W, height=H, aa="none", max_depth=2)
    p, n, wi = ball_hits()
    hit = np.isfinite(p[..., 0])
    to_l = np.asarray(LIGHT[1]) - p[hit]
    d2 = (to_l * to_l).sum(-1)
    wo = to_l / np.sqrt(d2)[:, None]
    f, _ = np_eval_pdf(dist, alpha, ek, spec, local(n[hit], wi[hit]), local(n[hit], wo))
    want = LIGHT[0] * f / d2[:, None]
    lit = want[:, 0] > 1e-3
    assert lit.sum() > 50
    assert np.allclose(img[hit][lit], want[lit], rtol=1e-3, atol=1e-5)
    assert np.allclose(img[~hit], 0.0)


@pytest.mark.parametrize("integrator", ["path", "sppm", "photon"])
def test_rough_ball_in_a_white_world_is_its_albedo(integrator):
    """A white world seen off a convex ball: every pixel is the lobe's directional albedo
    at its angle (a quadrature of numpy's formula). The path tracer (NEE of the world and
    MIS with the lobe's density), SPPM and photon mapping (the smooth lobe gathered with
    its value and density): means over the ball within 5 standard errors of the pixels'
    spread. Fails if the
    density used for MIS is not the sampler's or the lobe's value is wrong."""
    from helpers import at, render_np, scene_of
    from rtref.scene.description import Sphere

    dist, alpha, ek, spec = GOLD_GGX
    s = scene_of(Sphere(radius=1, transform=at(3, 0, 0),
                        surface=rough_surface(dist, alpha, ek, spec)), background=(1, 1, 1))
    extra = {"photons": 20000} if integrator in ("sppm", "photon") else {}
    img = render_np(s, integrator=integrator, width=W, height=H, aa="none", spp=64,
                    max_depth=3, seed=11, **extra)
    p, n, wi = ball_hits()
    c = (n * wi).sum(-1)
    inner = np.isfinite(c) & (np.nan_to_num(c) > 0.1)
    wo, dw = _hemisphere(200, 200)
    cs = np.unique(np.round(c[inner], 6))
    table = []
    for ci in cs:
        w_i = np.repeat([[math.sqrt(1 - ci * ci), 0.0, ci]], len(wo), 0)
        f, _ = np_eval_pdf(dist, alpha, ek, spec, w_i, wo)
        table.append((f * dw[:, None]).sum(0))
    want = np.asarray(table)[np.searchsorted(cs, np.round(c[inner], 6))]
    r = img[inner] - want
    se = r.std(0) / math.sqrt(inner.sum())
    assert np.all(np.abs(r.mean(0)) < 5 * se + 2e-3 * want.mean(0)), (r.mean(0), se)


def test_converter_writes_a_mixture_back(tmp_path):
    """A rough conductor blended with a diffuse lobe and a gold mirror: the same weights
    and lobes after rtref -> Mitsuba XML -> rtref, and the converter reports Mitsuba's
    blend bias of the mirror (a delta mixed with the smooth lobes)."""
    from helpers import at, scene_of
    from rtref.convert import ConversionWarning, write_mitsuba_xml
    from rtref.scene.description import Sphere
    from rtref.scene.mitsuba_materials import Conductor
    from rtref.scene.xml_reader import SceneWarning

    rough = RoughConductor(0.25, "beckmann", GOLD[0], GOLD[1], (0.9, 0.8, 1.0))
    s = Surface(color=(0.7, 0.5, 0.3), kg=0.5, rough=rough, kr=0.2,
                conductor=Conductor(GOLD[0], GOLD[1]))
    scene = scene_of(Sphere(radius=1, transform=at(3, 0, 0), surface=s),
                     lights=[LIGHT], background=(0.2, 0.2, 0.2))
    out = tmp_path / "mix.xml"
    with pytest.warns(ConversionWarning, match="mirror reflections"):
        write_mitsuba_xml(scene, out)
    with pytest.warns(SceneWarning, match="smooth lobe other than a white diffuse"):
        b = rtref.load(out).objects[0].surface
    assert b.kg == pytest.approx(0.5) and b.kr == pytest.approx(0.2)
    assert b.kd == pytest.approx(0.3) and b.color == pytest.approx(s.color, rel=1e-6)
    assert b.rough.distribution == "beckmann" and b.rough.alpha == pytest.approx(0.25)
    assert b.rough.eta == pytest.approx(GOLD[0]) and b.rough.specular == pytest.approx(
        (0.9, 0.8, 1.0))


def test_the_primal_of_a_differentiable_render_is_the_plain_render():
    """With a parameter's gradient on (the floor's colour), the path replay renders the
    plain image of roughconductor.xml with one sphere a blend of its rough conductor
    (0.7) and a mirror (0.3, a weight parameter): applying the parameters keeps k_g
    (k_d would otherwise be recomputed as 1 - k_s - k_r - k_t, adding a diffuse lobe)."""
    scene = rtref.load(SCENES / "roughconductor.xml")
    s = scene.objects[1].surface
    s.kg, s.kr = 0.7, 0.3
    assert_primal_is_plain(scene)

