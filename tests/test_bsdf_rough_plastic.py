"""Mitsuba's ``roughplastic`` as rtref's lobe ``k_c`` (rtref.materials.rough_plastic)
against Mitsuba: the coat's tables against Mitsuba's ``eval_reflectance``, ``f cos`` and
the density against Mitsuba's own BSDF (GGX and Beckmann, linear and nonlinear,
sample_visible true and false), the sampler against its density (chi-square), a render
against Mitsuba's on scenes/mitsuba/roughplastic-spheres.xml, the reader, the converter
and the light path types. What would make each fail is said in its docstring."""

from __future__ import annotations

import numpy as np
import pytest

import rtref
from helpers import assert_primal_is_plain, mitsuba_file_estimate
from rtref.core.backend import Array2f, Array3f, dr
from rtref.materials import rough_plastic
from rtref.scene import SceneError
from rtref.scene.mitsuba_materials import RoughPlastic
from rtref.scene.surface import Surface
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare
from test_bsdf_mitsuba_lobes import N, device, rgb_np
from test_bsdf_mitsuba_render import SENSOR
from test_mitsuba_reader import ALPHA, SCENES

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)
from mitsuba import chi2  # noqa: E402

mi.set_variant("llvm_ad_rgb")

FILE = SCENES / "roughplastic-spheres.xml"
CASES = [
    ("ggx", 0.15, 1.49, (0.8, 0.1, 0.1), (1.0, 1.0, 1.0), False, True),
    ("beckmann", 0.4, 1.6, (0.2, 0.7, 0.3), (0.9, 0.9, 0.6), True, False),
    ("ggx", 0.6, 1.33, (0.5, 0.5, 0.9), (1.0, 0.8, 1.0), True, True),
    ("beckmann", 0.1, 1.7, (0.9, 0.9, 0.9), (1.0, 1.0, 1.0), False, True),
]


def surface(case, kc=1.0):
    dist, alpha, eta, d, s, nonlinear, visible = case
    return Surface(color=(0.5, 0.5, 0.5), kc=kc, rough_plastic=RoughPlastic(
        d, s, eta, nonlinear, alpha, dist, visible))


def mi_plastic(case):
    dist, alpha, eta, d, s, nonlinear, visible = case
    return mi.load_dict({"type": "roughplastic", "distribution": dist, "alpha": alpha,
                         "int_ior": eta, "ext_ior": 1.0, "nonlinear": nonlinear,
                         "sample_visible": visible,
                         "diffuse_reflectance": {"type": "rgb", "value": list(d)},
                         "specular_reflectance": {"type": "rgb", "value": list(s)}})


def directions(theta_deg, phi=None):
    t = np.radians(np.asarray(theta_deg, np.float64))
    p = np.zeros_like(t) if phi is None else np.asarray(phi, np.float64)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)


def v3(a):
    a = np.asarray(a, np.float32)
    return Array3f(a[:, 0], a[:, 1], a[:, 2])


@pytest.mark.parametrize("alpha,dist,eta", [(0.15, "ggx", 1.49), (0.4, "beckmann", 1.6),
                                            (0.05, "ggx", 1.33)])
def test_internal_reflectance_is_mitsubas_quadrature(alpha, dist, eta):
    """The coat's internal reflectance ``2 mean(r(mu) mu)`` from rtref's own quadrature
    against Mitsuba's ``eval_reflectance`` at the same 64 cosines (index 1 / eta), and
    the transmittance table between 0 and 1, falling toward grazing. Fails if the
    quadrature's nodes, weights, masking or side of the Fresnel term differ."""
    t, r = rough_plastic.tables(alpha, dist == "beckmann", eta)
    mu = np.maximum(1e-6, np.linspace(0, 1, rough_plastic.RES)).astype(np.float32)
    wi = mi.Vector3f(np.sqrt(1 - mu * mu), np.zeros_like(mu), mu)
    kind = mi.MicrofacetType.GGX if dist == "ggx" else mi.MicrofacetType.Beckmann
    want = float(np.mean(np.asarray(mi.eval_reflectance(kind, alpha, alpha, wi, 1 / eta))
                         * mu) * 2)
    assert r == pytest.approx(want, rel=1e-5)
    assert np.all((t >= 0) & (t <= 1)) and t[-1] > 0.9 > t[1]


def _grid():
    ti, to = np.meshgrid(np.linspace(0, 89, 15), np.linspace(0, 89, 16))
    phi = np.radians(np.linspace(0, 330, ti.size))
    return directions(ti.ravel()), directions(to.ravel(), phi)


@pytest.mark.parametrize("case", CASES)
def test_value_and_density_are_mitsubas(case):
    """``f cos`` on a grid of directions against Mitsuba's ``roughplastic`` eval and the
    density against its pdf (Beckmann with visible normals: within Mitsuba's 0.35 % fit
    of the masking). The coat and the base are each tested (a grazing direction where
    the base dominates, the mirror direction where the coat does). Fails if the tables
    (transmittance, internal reflectance), nonlinear, the 1 / eta^2, the tint, G or the
    sampling probability of the coat differ from Mitsuba's."""
    bsdf, m, _ = device(surface(case))
    wi, wo = _grid()
    value, pdf = bsdf.eval_pdf(m, N, v3(wi), v3(wo))
    got, got_pdf = rgb_np(value), np.asarray(pdf, np.float64)
    b = mi_plastic(case)
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*(wi.T.astype(np.float32)))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    mo = mi.Vector3f(*(wo.T.astype(np.float32)))
    mv = np.asarray(b.eval(mi.BSDFContext(), si, mo))
    mv = mv.T if mv.shape[0] == 3 else mv
    mp = np.asarray(b.pdf(mi.BSDFContext(), si, mo), np.float64)
    assert np.allclose(got, mv, rtol=5e-4, atol=1e-6)
    loose = case[0] == "beckmann" and case[6]
    assert np.allclose(got_pdf, mp, rtol=4e-3 if loose else 5e-4, atol=1e-6)
    # The base alone (coat: F D G of a grazing pair far from the mirror direction).
    base = rgb_np(bsdf.eval(m, N, v3(directions([10.0])), v3(directions([80.0], [3.0]))))
    assert np.all(base > 1e-3)


@pytest.mark.parametrize("case", CASES[:2] + [CASES[3]])
@pytest.mark.parametrize("theta", [0.0, 50.0, 80.0])
def test_sampling_matches_its_density_chi2(case, theta):
    """Mitsuba's chi-square test at 1 % (fixed seed) of the sampled directions against
    the density, the lobe alone. Fails if the density is not the sampler's (the coat's
    probability from the table, the masking of the wrong distribution, the Jacobian of
    the half vector)."""
    bsdf, m, _ = device(surface(case))
    wi = v3(directions([theta]))

    def sample(s):
        bs = bsdf.sample(m, N, wi, s[0], Array2f(s[1], s[2]))
        return mi.Vector3f(bs.wo), mi.Float(dr.select(bs.valid & ~bs.delta, 1.0, 0.0))

    def pdf(wo):
        return mi.Float(bsdf.pdf(m, N, wi, Array3f(wo)))

    test = chi2.ChiSquareTest(domain=chi2.SphericalDomain(), sample_func=sample,
                              pdf_func=pdf, sample_dim=3, sample_count=300_000, seed=7,
                              res=101, ires=16)
    assert test.run(), test.messages


@pytest.mark.slow
def test_path_agrees_with_mitsuba_on_the_same_file():
    """rtref's path tracer against Mitsuba's on scenes/mitsuba/roughplastic-spheres.xml
    (GGX red, nonlinear tinted Beckmann green sampled without visible normals, a blend
    with a diffuse lobe), compare rejecting at alpha 1e-3. Fails if a value read from
    the file or the lobe is wrong (the tables, nonlinear, the index: rejected)."""
    test = render_estimate(rtref.load(FILE), seed=1, integrator="path", spp=256)
    ref = mitsuba_file_estimate(FILE, 32)
    c = compare(test, ref, alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)


def test_reader_values_and_refusals():
    """The file's alpha, distribution, index, colours, nonlinear and sample_visible are
    read, the blend weighs the lobe; a textured specular_reflectance is refused,
    located."""
    objs = rtref.load(FILE).objects
    s, g, b = (objs[k].surface for k in (1, 2, 3))
    assert s.kc == 1.0 and s.kd == 0.0 and s.rough_plastic.distribution == "ggx"
    assert s.rough_plastic.eta == pytest.approx(1.49 / 1.000277)  # polypropylene in air
    assert g.rough_plastic.nonlinear and not g.rough_plastic.sample_visible
    assert g.rough_plastic.specular == pytest.approx((0.9, 0.9, 0.6))
    assert g.rough_plastic.alpha == pytest.approx(0.4) and b.kc == pytest.approx(0.7)
    tex = '<texture type="bitmap" name="specular_reflectance"><string name="filename" ' \
          'value="bitmap-ramp.png"/></texture>'
    xml = f"""<scene version="3.0.0">
        <shape type="sphere"><bsdf type="roughplastic">{tex}</bsdf></shape>
        {SENSOR}</scene>"""
    with pytest.raises(SceneError) as e:
        rtref.loads(xml, base_dir=SCENES, source_name="q-rp.xml")
    msg = str(e.value)
    assert "q-rp.xml:2:" in msg and "'specular_reflectance'" in msg, msg


def test_converter_writes_it_back(tmp_path):
    """rtref -> Mitsuba XML -> rtref gives the same rough plastics. Fails if the
    converter drops the lobe or writes a value (nonlinear, sample_visible, the index,
    a colour) wrongly."""
    from rtref.convert import write_mitsuba_xml

    scene = rtref.load(FILE)
    out = tmp_path / "roughplastic.xml"
    write_mitsuba_xml(scene, out)
    back = rtref.load(out)
    for a, b in zip(scene.objects, back.objects, strict=True):
        assert a.surface.kc == pytest.approx(b.surface.kc)
        assert a.surface.rough_plastic == b.surface.rough_plastic


def test_light_path_types_are_glossy_coat_and_diffuse_base():
    """The coat is ``G`` and the base ``D``: their values split exactly by the masks."""
    from rtref.device.effects import analyse
    from rtref.lpe.classes import VertexTypes

    fx = analyse(rtref.load(FILE))
    assert fx.rough_plastic and VertexTypes.of(fx).smooth == "DG"
    assert "rough plastic" in fx.describe()
    bsdf, m, _ = device(surface(CASES[0]))
    wi, wo = Array3f(0.3, 0, 0.9539392), Array3f(-0.2, 0.1, 0.9746794)
    whole, diffuse, glossy = (rgb_np(bsdf.eval(m, N, wi, wo, lobes=k)) for k in (
        None, (True, False), (False, True)))
    assert np.all(glossy > 0) and np.all(diffuse > 0)
    assert np.allclose(diffuse + glossy, whole, rtol=1e-6)


def test_every_row_reads_inside_the_table():
    """Rows without the lobe (here after the plastics, as a mesh floor's row follows the
    spheres') start inside the table: a start past its end read memory out of bounds
    (garbage, sometimes NaN, times k_c = 0) and darkened a render by 20 % at random."""
    surfaces = [Surface(), surface(CASES[0]), Surface(), surface(CASES[1]), Surface()]
    out, table = rough_plastic.rows(surfaces)
    size = dr.width(table.data)
    assert size == 2 * rough_plastic.RES
    assert all(0 <= b and b + rough_plastic.RES <= size for b in out["c_base"])
    assert out["c_base"][1] != out["c_base"][3]


def test_photon_bookkeeping_holds_through_it():
    """``emitted = absorbed + escaped + truncated`` within the roulette's noise (z < 4) on
    the scene file: photons are stored on the lobe (as on the rough conductor) and its
    albedo is estimated by a sample of it. Taking the closed form (k_d C, which leaves
    the lobe out) gives z -3.8 at 20 000 photons, -12 at these 200 000 (measured)."""
    from rtref.device.scene import build
    from rtref.photon.trace import trace_photons

    photons, st = trace_photons(build(rtref.load(FILE), 8, 8), 200_000, seed=3)
    assert np.all(np.abs(st.z()) < 4.0), st.z()
    assert st.stored == len(photons) > 0


def shell():
    """A point light inside a closed rough plastic shell (radius 4) around a diffuse
    sphere, the camera inside: most light reaches the camera off the lobe."""
    scene = rtref.loads(
        '<scene><camera fov="60"><position x="0" y="0" z="0"/></camera>'
        '<light int="20"><position x="0" y="0" z="1.5"/></light>'
        '<sphere radius="4"><surface><color r="1" g="1" b="1"/></surface></sphere>'
        '<sphere radius="1"><position x="3" y="0" z="0"/><surface><color r="0.8" g="0.8" '
        'b="0.8"/></surface></sphere></scene>')
    scene.objects[0].surface.kc = 1.0
    scene.objects[0].surface.rough_plastic = RoughPlastic((0.7, 0.6, 0.5), (1, 1, 1), 1.5,
                                                          False, 0.3, "ggx", True)
    return scene


@pytest.mark.parametrize("integrator,extra", [
    ("photon", dict(spp=4, photons=100_000)), ("sppm", dict(spp=8, photons=30_000)),
    ("photon", dict(spp=4, photons=100_000, final_gather=8))])
def test_photon_estimates_agree_with_the_path_tracer(integrator, extra):
    """The shell's image mean from the photon estimates (SPPM carries the visible point's
    material, its table included) against the path tracer's: measured 0.987 - 1.006
    (seeds 2 - 4), final gathering 1.003 and 0.999; reading Lambert's irradiance table
    where gather rays land on the lobe (leaving out the coat and its transmittance)
    gives 0.62."""
    from rtref.rendering.render import render_result

    scene = shell()
    kw = dict(width=32, height=24, max_depth=16)
    ref = np.asarray(render_result(scene, integrator="path", spp=64, seed=1, **kw).film.image)
    img = np.asarray(render_result(scene, integrator=integrator, seed=2, **kw, **extra)
                     .film.image)
    assert img.mean() == pytest.approx(ref.mean(), rel=0.05), img.mean() / ref.mean()


def test_the_primal_of_a_differentiable_render_is_the_plain_render():
    """With a parameter's gradient on (the floor's colour), the path replay renders the
    plain image of the scene file with one sphere a blend of its rough plastic (0.7)
    and a mirror (0.3, a weight parameter): applying the parameters keeps k_c (k_d would
    otherwise be recomputed as 1 - k_s - k_r - k_t, adding a diffuse lobe)."""
    scene = rtref.load(FILE)
    s = scene.objects[1].surface
    s.kc, s.kr = 0.7, 0.3
    assert_primal_is_plain(scene)
