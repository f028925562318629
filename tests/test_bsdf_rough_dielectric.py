"""Mitsuba's ``roughdielectric`` as rtref's lobe ``k_q`` (rtref.materials.rough_dielectric)
against Mitsuba: ``f cos`` and the density against Mitsuba's own BSDF on both sides and
both halves of the sphere (GGX and Beckmann, sample_visible true and false), the sampler
against its density (chi-square over the whole sphere), the white furnace (energy kept
by reflection plus transmission against the density's mass), a render against
Mitsuba's on scenes/mitsuba/roughdielectric.xml, the reader's refusals, the converter,
the photon tracer's flux and the light path type. What would make each fail is said in
its docstring."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rtref
from helpers import assert_primal_is_plain, glass_ball_furnace, mitsuba_file_estimate
from rtref.core.backend import Array2f, Array3f, Float, dr
from rtref.scene import SceneError
from rtref.scene.mitsuba_materials import RoughDielectric
from rtref.scene.surface import Surface
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare
from test_bsdf_mitsuba_lobes import N, device, rgb_np
from test_bsdf_mitsuba_render import SENSOR
from test_mitsuba_reader import SCENES

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)
from mitsuba import chi2  # noqa: E402

mi.set_variant("llvm_ad_rgb")

CASES = [("ggx", 0.2, 1.5, True), ("ggx", 0.5, 1.33, False), ("beckmann", 0.15, 1.5, True),
         ("beckmann", 0.4, 1.7, False)]


def rough_surface(dist="ggx", alpha=0.3, eta=1.5, visible=True, kq=1.0):
    return Surface(kq=kq, rough_dielectric=RoughDielectric(alpha, dist, eta, visible))


def directions(theta_deg, phi=None):
    t = np.radians(np.asarray(theta_deg, np.float64))
    p = np.zeros_like(t) if phi is None else np.asarray(phi, np.float64)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)


def v3(a):
    a = np.asarray(a, np.float32)
    return Array3f(a[:, 0], a[:, 1], a[:, 2])


def mi_rough(dist, alpha, eta, visible):
    return mi.load_dict({"type": "roughdielectric", "distribution": dist, "alpha": alpha,
                         "int_ior": eta, "ext_ior": 1.0, "sample_visible": visible})


def sphere_grid():
    """``wi`` and ``wo`` over the whole sphere (both sides, reflection and transmission)."""
    ti, to = np.meshgrid(np.linspace(1, 179, 17), np.linspace(1, 179, 19))
    phi = np.radians(np.linspace(0, 330, ti.size))
    return directions(ti.ravel()), directions(to.ravel(), phi)


def mi_eval_pdf(b, wi, wo):
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*(wi.T.astype(np.float32)))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    mo = mi.Vector3f(*(wo.T.astype(np.float32)))
    mv = np.asarray(b.eval(mi.BSDFContext(), si, mo))
    mv = mv.T if mv.shape[0] == 3 else mv
    return mv, np.asarray(b.pdf(mi.BSDFContext(), si, mo), np.float64)


@pytest.mark.parametrize("case", CASES)
def test_value_and_density_are_mitsubas(case):
    """``f cos`` against Mitsuba's ``roughdielectric`` eval (radiance mode) for ``wi`` and
    ``wo`` over the whole sphere: reflection and transmission, from outside and inside;
    the density against Mitsuba's pdf (GGX: the same; Beckmann with visible normals:
    within Mitsuba's 0.35 % fit of the masking). Fails if the generalised half vector,
    the transmission's Jacobian, the radiance scale, the Fresnel side, G, or the
    scaled alpha of ``sample_visible = false`` is wrong."""
    dist, alpha, eta, visible = case
    bsdf, m, _ = device(rough_surface(dist, alpha, eta, visible))
    wi, wo = sphere_grid()
    value, pdf = bsdf.eval_pdf(m, N, v3(wi), v3(wo))
    got, got_pdf = rgb_np(value), np.asarray(pdf, np.float64)
    mv, mp = mi_eval_pdf(mi_rough(dist, alpha, eta, visible), wi, wo)
    assert np.allclose(got, mv, rtol=5e-4, atol=1e-5)
    loose = dist == "beckmann" and visible
    assert np.allclose(got_pdf, mp, rtol=4e-3 if loose else 5e-4, atol=1e-5)
    crossed = wi[:, 2] * wo[:, 2] < 0
    for side in (crossed, ~crossed):  # both halves are tested, not zeros against zeros
        assert np.count_nonzero(got[side, 0] > 1e-3) >= 4
    assert np.allclose(got[:, 0], got[:, 1]) and np.allclose(got[:, 0], got[:, 2])


@pytest.mark.parametrize("dist,alpha,visible,kq", [
    ("ggx", 0.2, True, 1.0), ("ggx", 0.5, False, 1.0), ("beckmann", 0.3, True, 1.0),
    ("beckmann", 0.3, False, 1.0), ("ggx", 0.3, True, 0.6)])
@pytest.mark.parametrize("theta", [10.0, 60.0, 150.0])
def test_sampling_matches_its_density_chi2(dist, alpha, visible, kq, theta):
    """Mitsuba's chi-square test at 1 % (fixed seed) of the sampled directions (the
    whole sphere) against the density, the lobe alone and mixed with a diffuse one
    (k_d 0.4); ``wi`` from outside and (150 degrees) from inside. Fails if the density
    is not the sampler's (the transmission's Jacobian, the reflection probability F,
    the scaled alpha of Walter's sampler, the masking of the wrong distribution), or if
    the sampler refracts with the wrong index."""
    bsdf, m, _ = device(rough_surface(dist, alpha, 1.5, visible, kq))
    wi = v3(directions([theta]))

    def sample(s):
        bs = bsdf.sample(m, N, wi, s[0], Array2f(s[1], s[2]))
        return mi.Vector3f(bs.wo), mi.Float(dr.select(bs.valid & ~bs.delta, 1.0, 0.0))

    def pdf(wo):
        return mi.Float(bsdf.pdf(m, N, wi, Array3f(wo)))

    # The refracted lobe is narrower than the reflected one: a finer integration of
    # the density per cell (ires) than the rough conductor's test needs.
    test = chi2.ChiSquareTest(domain=chi2.SphericalDomain(), sample_func=sample,
                              pdf_func=pdf, sample_dim=3, sample_count=300_000, seed=7,
                              res=101, ires=24)
    assert test.run(), test.messages


def _sampled(bsdf, m, theta, n=400_000, seed=3):
    rng = np.random.default_rng(seed)
    u = rng.random((3, n)).astype(np.float32)
    wi = v3(np.repeat(directions([theta]), n, 0))
    bs = bsdf.sample(m, N, wi, Float(u[0]), Array2f(Float(u[1]), Float(u[2])))
    valid = np.asarray(bs.valid)
    w = np.where(valid[:, None], rgb_np(bs.weight), 0.0)
    return valid, w, np.asarray(bs.eta, np.float64), np.asarray(bs.wo[2], np.float64)


@pytest.mark.parametrize("dist,alpha,visible", [("ggx", 0.1, True), ("beckmann", 0.4, False)])
@pytest.mark.parametrize("theta", [0.0, 70.0, 140.0])
def test_sample_weight_is_eval_over_pdf_and_flux_is_kept(dist, alpha, visible, theta):
    """A smooth interface keeps the flux: with the radiance scale undone (``eta^2`` on
    crossing, what the photon tracer applies), the mean sample weight is the directional
    albedo, which a nearly smooth GGX surface (alpha 0.1) at normal incidence holds near
    1 (G ~ 1); the crossing samples report ``eta_t / eta_i`` (1.5 from outside, 1/1.5
    from inside) and lie on the other side. Mitsuba's own sample weight agrees in mean
    with visible normals. Fails if ``bs.eta`` is wrong or missing (flux off by eta^2),
    the radiance scale is dropped, or the weight is not ``eval / pdf``."""
    bsdf, m, _ = device(rough_surface(dist, alpha, 1.5, visible))
    valid, w, eta, wz = _sampled(bsdf, m, theta)
    ci = math.cos(math.radians(theta))
    crossed = valid & (wz * ci < 0)
    want_eta = 1.5 if ci > 0 else 1 / 1.5
    assert np.allclose(eta[crossed], want_eta) and np.all(eta[valid & ~crossed] == 1.0)
    flux = w[:, 0] * eta * eta
    n = len(valid)
    mean, se = flux.mean(), flux.std() / math.sqrt(n)
    assert mean <= 1.0 + 5 * se
    if dist == "ggx" and theta == 0.0:
        assert mean > 0.97
    # Mitsuba's sample() in radiance mode: the same expectation of the radiance weight.
    b = mi_rough(dist, alpha, 1.5, visible)
    rng = np.random.default_rng(5)
    u = rng.random((3, n)).astype(np.float32)
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*(np.repeat(directions([theta]), n, 0).T.astype(np.float32)))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    bs, mw = b.sample(mi.BSDFContext(), si, mi.Float(u[0]), mi.Point2f(u[1], u[2]))
    mw = np.asarray(mw)[0] if np.asarray(mw).ndim == 2 else np.asarray(mw)
    mw = np.where(np.isfinite(mw), mw, 0.0)
    if visible:
        assert abs(mw.mean() - w[:, 0].mean()) < 5 * (mw.std() + w[:, 0].std()) / math.sqrt(n)


@pytest.mark.parametrize("dist,visible", [("beckmann", False), ("beckmann", True),
                                           ("ggx", False)])
@pytest.mark.parametrize("theta", [30.0, 150.0])
def test_a_near_smooth_lobe_keeps_its_expectation(dist, visible, theta):
    """At alpha 1e-4 (Mitsuba's clamp; a textured alpha of 0) rtref's mean sample weight
    equals Mitsuba's with visible normals (whose weight has no D: a reference of the
    lobe's albedo), within 5 standard errors. Fails for Walter's sampler where D is
    evaluated from ``1 - cos^2 theta_m``, which float32 rounds in steps of 12 alpha^2
    (10-15 % low); with visible normals D cancels in the weight (its coarse values in
    next-event estimation and MIS are caught by the near-smooth file, below)."""
    alpha = 1e-4
    bsdf, m, _ = device(rough_surface(dist, alpha, 1.5, visible))
    valid, w, _, _ = _sampled(bsdf, m, theta)
    n = len(valid)
    b = mi_rough(dist, alpha, 1.5, True)
    rng = np.random.default_rng(7)
    u = rng.random((3, n)).astype(np.float32)
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*(np.repeat(directions([theta]), n, 0).T.astype(np.float32)))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    _, mw = b.sample(mi.BSDFContext(), si, mi.Float(u[0]), mi.Point2f(u[1], u[2]))
    mw = np.asarray(mw)[0] if np.asarray(mw).ndim == 2 else np.asarray(mw)
    mw = np.where(np.isfinite(mw), mw, 0.0)
    se = (mw.std() + w[:, 0].std()) / math.sqrt(n)
    assert abs(w[:, 0].mean() - mw.mean()) < 5 * se + 1e-4, (w[:, 0].mean(), mw.mean())


FILE = SCENES / "roughdielectric-spheres.xml"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["roughdielectric-spheres", "roughdielectric-near-smooth"])
def test_path_agrees_with_mitsuba_on_the_same_file(name):
    """rtref's path tracer against Mitsuba's on scenes/mitsuba/roughdielectric-spheres.xml
    (GGX glass, Beckmann water sampled without visible normals, a blend with a diffuse
    lobe) and on its near-smooth sibling (alpha 1e-4), compare rejecting at alpha 1e-3.
    Fails if a value read from the file or the lobe is wrong (the radiance scale
    dropped, the wrong side's index, G dropped, the density off by the Jacobian: all
    rejected), or where D is evaluated from 1 - cos^2 theta_m (relmse 0.017 on the
    near-smooth file)."""
    path = SCENES / f"{name}.xml"
    test = render_estimate(rtref.load(path), seed=1, integrator="path", spp=256)
    ref = mitsuba_file_estimate(path, 32)
    c = compare(test, ref, alpha=1e-3)
    assert c.verdict == "same", (c.p_value, c.metrics)


def test_reader_values_and_refusals():
    """The file's alpha, distribution, indices and sample_visible are read, and the blend
    weighs the lobe; a non-positive alpha_v, a tint and a mix with a rough conductor are
    refused, each located (a mix with a one-sided diffuse lobe is exact now that the
    lobe is black from the back: tests/test_mitsuba_wrappers.py, one-sided.xml)."""
    objs = rtref.load(FILE).objects
    s, w, b = objs[2].surface, objs[3].surface, objs[4].surface
    assert s.kq == 1.0 and s.kd == 0.0 and s.rough_dielectric == RoughDielectric(
        pytest.approx(0.2), "ggx", 1.5, True)
    assert w.rough_dielectric.distribution == "beckmann" and not w.rough_dielectric \
        .sample_visible and w.rough_dielectric.eta == pytest.approx(1.333, abs=1e-3)
    assert b.kq == pytest.approx(0.6) and b.kd == pytest.approx(0.4)
    assert b.rough_dielectric.eta == pytest.approx(1.5046 / 1.000277)  # bk7 in air
    xml = f"""<scene version="3.0.0">
        <shape type="sphere"><bsdf type="roughdielectric"><float name="alpha_u" value="0.1"/>
            <float name="alpha_v" value="0"/></bsdf></shape>
        <shape type="sphere"><bsdf type="roughdielectric">
            <rgb name="specular_transmittance" value="0.5, 1, 1"/></bsdf></shape>
        {SENSOR}</scene>"""
    with pytest.raises(SceneError) as e:
        rtref.loads(xml, base_dir=SCENES, source_name="q-rough.xml")
    msg = str(e.value)
    assert "q-rough.xml:2:" in msg and "'alpha_v'" in msg, msg
    assert "q-rough.xml:4:" in msg and "specular_transmittance" in msg, msg
    mixed = f"""<scene version="3.0.0"><shape type="sphere"><bsdf type="blendbsdf">
        <float name="weight" value="0.5"/>
        <bsdf type="twosided"><bsdf type="roughconductor"/></bsdf>
        <bsdf type="roughdielectric"/></bsdf></shape>
        {SENSOR}</scene>"""
    with pytest.raises(SceneError, match="rough dielectric .* mixed with"):
        rtref.render(rtref.loads(mixed, source_name="q-mix.xml"), width=4, height=4, spp=1)


def test_converter_writes_it_back(tmp_path):
    """rtref -> Mitsuba XML -> rtref gives the same rough dielectrics (and the blend's
    weights). Fails if the converter drops the lobe, makes it two-sided, or writes a
    value (sample_visible, the index) wrongly."""
    from rtref.convert import write_mitsuba_xml

    scene = rtref.load(FILE)
    out = tmp_path / "roughdielectric.xml"
    write_mitsuba_xml(scene, out)
    back = rtref.load(out)
    for a, b in zip(scene.objects, back.objects, strict=True):
        assert a.surface.kq == pytest.approx(b.surface.kq)
        assert a.surface.kd == pytest.approx(b.surface.kd)
        assert a.surface.rough_dielectric == b.surface.rough_dielectric


def test_light_path_type_is_glossy():
    """The lobe is typed G, like the rough conductor: its reflection and its transmission
    go to the glossy mask of light path expressions, the diffuse part to D."""
    from rtref.device.effects import analyse
    from rtref.lpe.classes import VertexTypes

    fx = analyse(rtref.load(FILE))
    assert fx.rough_dielectric and "G" in VertexTypes.of(fx).smooth
    assert "rough dielectric" in fx.describe()
    bsdf, m, _ = device(Surface(color=(0.5, 0.5, 0.5), kq=0.6,
                                rough_dielectric=RoughDielectric(0.3, "ggx", 1.5)))
    wi = Array3f(0.3, 0, 0.9539392)
    for wo in (Array3f(-0.2, 0.1, 0.9746794), Array3f(-0.2, 0.1, -0.9746794)):
        whole, diffuse = (rgb_np(bsdf.eval(m, N, wi, wo, lobes=k)) for k in (None,
                                                                              (True, False)))
        glossy = rgb_np(bsdf.eval(m, N, wi, wo, lobes=(False, True)))
        assert np.all(glossy > 0)
        assert np.allclose(diffuse + glossy, whole, rtol=1e-6)
    assert np.all(diffuse == 0)  # no diffuse value through the surface


def furnace_sphere(kq=0.5, alpha=0.5):
    """A white environment around a sphere, half white diffuse, half GGX rough glass."""
    scene = rtref.loads(
        '<scene><camera fov="30"><position x="-5" y="0" z="0"/></camera>'
        '<background><color r="1" g="1" b="1"/></background><sphere radius="1">'
        '<surface><color r="1" g="1" b="1"/></surface></sphere></scene>')
    scene.objects[0].surface.kq = kq
    scene.objects[0].surface.rough_dielectric = RoughDielectric(alpha, "ggx", 1.5)
    return scene


@pytest.mark.parametrize("kq", [0.5, 1.0])
def test_photon_bookkeeping_holds_through_it(kq):
    """Photons are stored on the lobe (smooth, as on the rough conductor) and carry flux:
    ``emitted = absorbed + escaped + truncated`` within the roulette's noise (z < 4) on
    the rough glass sphere (every photon meets it) and on the scene file, the absorbed
    share summed from the lobe's albedo in flux. Fails if the albedo keeps the radiance
    scale of a crossing (z 5.2 and 10.2 on the sphere, measured)."""
    from rtref.device.scene import build
    from rtref.photon.trace import trace_photons

    for scene, n in ((furnace_sphere(kq), 100_000), (rtref.load(FILE), 20_000)):
        photons, st = trace_photons(build(scene, 8, 8), n, seed=3)
        assert np.all(np.abs(st.z()) < 4.0), st.z()
        assert st.stored == len(photons) > 0


@pytest.mark.parametrize("integrator,extra", [
    ("photon", dict(spp=16, photons=400_000)), ("sppm", dict(spp=16, photons=100_000)),
    ("photon", dict(spp=4, photons=100_000, final_gather=8))])
def test_photon_estimates_agree_with_the_path_tracer_inside_it(integrator, extra):
    """A white environment seen through a sphere that is half white diffuse, half GGX
    rough glass (alpha 0.5): the photon estimates against the path tracer's image over
    the sphere (its inside lit through the lobe only, photons stored on both of its
    sides). Seeds 2-4 measured within 4 % (the estimates' noise: a narrower lobe, alpha
    0.1, spreads them by +-30 % at this budget); photons that keep the radiance
    compression of a crossing make the light inside 1/eta^2 too weak, 19 % low here (run
    with that error: 0.81, 0.82 of the path tracer's). Final gathering is within 1 %;
    reading Lambert's irradiance table where gather rays land on the lobe gives 0.80.
    8 % separates them."""
    from rtref.rendering.render import render_result

    scene = furnace_sphere()
    kw = dict(width=32, height=24, max_depth=64)
    ref = render_result(scene, integrator="path", spp=256, seed=1, **kw).film.image
    img = render_result(scene, integrator=integrator, seed=2, **kw, **extra).film.image
    a, b = (float(np.asarray(x)[8:16, 12:20].mean()) for x in (img, ref))
    assert a == pytest.approx(b, rel=0.08), (a, b, a / b)


@pytest.mark.parametrize("integrator,extra", [
    ("photon", dict(spp=16, photons=5_000)), ("sppm", dict(spp=16, photons=5_000)),
    ("photon", dict(spp=16, photons=5_000, final_gather=4))])
def test_photon_eye_paths_go_on_through_a_near_smooth_glass(integrator, extra):
    """A white environment seen through a sphere of GGX rough glass with alpha 1e-3 and no
    diffuse lobe: the eye paths of photon mapping and SPPM sample on through the glossy
    lobe and see the environment, L = 1 (a white furnace: the lobe loses under 1e-3 at
    this alpha; the path tracer gives 1.0004). Reading the photons on the glass through
    the narrow lobe instead gave 0.035, 0.043 and 0.027 (measured), the environment's
    Fresnel reflection alone. The mean over the sphere within 5 standard errors of the
    pixels' spread and 1 %."""
    from rtref.rendering.render import render_result

    scene = furnace_sphere(kq=1.0, alpha=1e-3)
    img = render_result(scene, integrator=integrator, seed=2, width=32, height=24,
                        max_depth=64, **extra).film.image
    inside = np.asarray(img)[8:16, 12:20]
    se = inside.std() / math.sqrt(inside.size)
    assert abs(inside.mean() - 1.0) < 5 * se + 0.01, (inside.mean(), se)


@pytest.mark.parametrize("integrator,extra,max_depth", [
    ("photon", dict(photons=400_000), 64),
    ("photon", dict(photons=400_000, final_gather=4), 64),
    ("sppm", dict(photons=20_000, radius=0.05), 64),
    ("photon", dict(photons=400_000, final_gather=8), 4)])
def test_photon_estimates_see_a_diffuse_sphere_inside_near_smooth_glass(integrator, extra,
                                                                        max_depth):
    """A white diffuse sphere inside a ball of GGX glass (alpha 1e-3, no diffuse lobe) in
    a white environment: L = 1 everywhere (a furnace). Seen through the glass, the inner
    sphere is the visible point, its light came through the glass (``L G+ D``): the
    caustic map holds it, and gather rays go on through the glass to the inner sphere.
    Measured at seeds 2, 3, 5 over the inner sphere: photon 1.036, 1.035, 0.976, with
    final gathering 1.053, 1.047, 0.956, SPPM 0.966, 0.963, 1.058 (photon noise is shared
    by neighbouring pixels; at 1.6 M photons the photon mapper gives 1.000 and 1.009).
    Failing: 0.034 and 0.066 where the eye path ended at the glass, 0.10 with final
    gathering where the gather rays read the photons on the glass and the caustic map
    lacked ``L G+ D``. Within 0.12 of 1. At ``max_depth`` 4 the reference is the path
    tracer's 0.959 (measured; photon mapping gives 0.995 there): final gathering gave
    2.906 where a gather ray at the depth limit read the direct photons on the glass,
    which the caustic map at the inner sphere counts too."""
    from rtref.rendering.render import render_result

    scene = glass_ball_furnace()
    kw = dict(width=32, height=24, max_depth=max_depth)
    img = render_result(scene, integrator=integrator, seed=2, spp=16, **kw, **extra)
    inner = float(np.asarray(img.film.image)[9:15, 13:19].mean())
    want = 1.0
    if max_depth < 64:  # a truncated sum: the path tracer's
        ref = render_result(scene, integrator="path", seed=1, spp=256, **kw).film.image
        want = float(np.asarray(ref)[9:15, 13:19].mean())
    assert abs(inner - want) < 0.12, (inner, want)


def test_the_primal_of_a_differentiable_render_is_the_plain_render():
    """With a parameter's gradient on (the floor's colour), the path replay renders the
    plain image of the scene file with one sphere a blend of its rough dielectric (0.7)
    and a mirror (0.3, a weight parameter): applying the parameters keeps k_q (k_d would
    otherwise be recomputed as 1 - k_s - k_r - k_t, adding a diffuse lobe)."""
    scene = rtref.load(FILE)
    s = scene.objects[2].surface
    s.kq, s.kr = 0.7, 0.3
    assert_primal_is_plain(scene)
