"""The surface mixture's sampling against its density (Mitsuba's chi-square harness),
energy conservation, reciprocity and the delta lobes."""

import math

import numpy as np
import pytest

from rtref.core.backend import Array2f, Array3f, Bool, Color3f, Float, dr
from rtref.materials.bsdf import SurfaceBSDF
from rtref.materials.surface import Material

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)

mi.set_variant("llvm_ad_rgb")
from mitsuba import chi2  # noqa: E402


class Lobes:
    def __init__(self, diffuse=False, phong=False, mirror=False, dielectric=False):
        self.diffuse, self.phong, self.mirror, self.dielectric = diffuse, phong, mirror, dielectric


def material(kd=0.0, ks=0.0, n=20.0, kr=0.0, kt=0.0, eta=1.5, color=(0.8, 0.6, 0.4)):
    return Material(Color3f(*color), Float(kd), Float(ks), Float(n), Float(kr), Float(kt),
                    Float(eta), Color3f(0.0))


def lobes_of(m_kwargs):
    return Lobes(diffuse=m_kwargs.get("kd", 0) > 0, phong=m_kwargs.get("ks", 0) > 0,
                 mirror=m_kwargs.get("kr", 0) > 0, dielectric=m_kwargs.get("kt", 0) > 0)


N = Array3f(0, 0, 1)


def adapters(m_kwargs, theta_deg):
    m = material(**m_kwargs)
    bsdf = SurfaceBSDF(lobes_of(m_kwargs))
    t = math.radians(theta_deg)
    wi = Array3f(math.sin(t), 0, math.cos(t))

    def sample(s):
        bs = bsdf.sample(m, N, wi, s[0], Array2f(s[1], s[2]))
        # Only the smooth lobes have a density; deltas are tested separately.
        w = dr.select(bs.valid & ~bs.delta, 1.0, 0.0)
        return mi.Vector3f(bs.wo), mi.Float(w)

    def pdf(wo):
        return mi.Float(bsdf.pdf(m, N, wi, Array3f(wo)))

    return sample, pdf


CASES = [
    ({"kd": 1.0}, "diffuse"),
    ({"ks": 1.0, "n": 1.0}, "phong n=1"),
    ({"ks": 1.0, "n": 20.0}, "phong n=20"),
    ({"ks": 1.0, "n": 100.0}, "phong n=100"),
    ({"kd": 0.6, "ks": 0.4, "n": 40.0}, "diffuse+phong"),
    ({"kd": 0.3, "ks": 0.3, "n": 10.0, "kr": 0.2, "kt": 0.2}, "all four lobes"),
]


@pytest.mark.parametrize("m_kwargs,name", CASES, ids=[c[1] for c in CASES])
@pytest.mark.parametrize("theta", [0.0, 45.0, 80.0, 89.0])
def test_sampling_matches_the_density_chi2(m_kwargs, name, theta):
    """Mitsuba's chi-square test at significance 1% (fixed seed, so deterministic).

    The grid is finer than the harness's default (101 cells, 4 sub-cells): with it the
    density of a Phong lobe with n = 100 integrated to 1.036 near the pole, which the
    test rightly rejects; 201 x 8 integrates it to 1.002.
    """
    sample, pdf = adapters(m_kwargs, theta)
    test = chi2.ChiSquareTest(domain=chi2.SphericalDomain(), sample_func=sample,
                              pdf_func=pdf, sample_dim=3, sample_count=400_000, seed=7,
                              res=201, ires=8)
    assert test.run(), test.messages


def _albedo(m_kwargs, theta, n=400_000, seed=3):
    m = material(**m_kwargs)
    bsdf = SurfaceBSDF(lobes_of(m_kwargs))
    t = math.radians(theta)
    wi = Array3f(math.sin(t), 0, math.cos(t))
    rng = np.random.default_rng(seed)
    u = rng.random((3, n)).astype(np.float32)
    bs = bsdf.sample(m, N, wi, Float(u[0]), Array2f(Float(u[1]), Float(u[2])))
    w = np.stack([np.asarray(bs.weight[c]) for c in range(3)], 1)
    return w.mean(0), w.std(0) / math.sqrt(n)


@pytest.mark.parametrize("m_kwargs", [
    {"kd": 1.0, "color": (1, 1, 1)}, {"ks": 1.0, "n": 1.0}, {"ks": 1.0, "n": 50.0},
    {"kr": 1.0}, {"kt": 1.0, "eta": 1.5}, {"kt": 1.0, "eta": 1 / 1.5},
    {"kd": 0.5, "ks": 0.2, "kr": 0.1, "kt": 0.2, "color": (1, 1, 1)}])
@pytest.mark.parametrize("theta", [0.0, 30.0, 60.0, 85.0])
def test_directional_albedo_is_at_most_one(m_kwargs, theta):
    mean, se = _albedo(m_kwargs, theta)
    # Lossless lobes reach 1 at normal incidence; the bound must hold within 5 sigma.
    # (The dielectric's transmitted radiance is scaled by 1/eta^2, which makes a single
    # interface look lossy or gainy; its energy check is the sphere furnace.)
    if m_kwargs.get("kt"):
        return
    assert np.all(mean <= 1 + 5 * se + 1e-6), (mean, se)


def test_lossless_diffuse_and_mirror_reach_one():
    mean, se = _albedo({"kd": 1.0, "color": (1, 1, 1)}, 20.0)
    assert mean == pytest.approx(1.0, abs=float(5 * se.max()) + 1e-6)
    mean, _ = _albedo({"kr": 1.0}, 70.0)
    assert mean == pytest.approx(1.0)


@pytest.mark.parametrize("m_kwargs", [{"kd": 1.0}, {"ks": 1.0, "n": 7.0},
                                      {"kd": 0.5, "ks": 0.5, "n": 30.0}])
def test_smooth_lobes_are_reciprocal(m_kwargs):
    rng = np.random.default_rng(5)
    a = rng.normal(size=(3, 1000))
    b = rng.normal(size=(3, 1000))
    a[2], b[2] = np.abs(a[2]), np.abs(b[2])
    a /= np.linalg.norm(a, axis=0)
    b /= np.linalg.norm(b, axis=0)
    m = material(**m_kwargs)
    bsdf = SurfaceBSDF(lobes_of(m_kwargs))
    wa, wb = Array3f(*map(Float, a)), Array3f(*map(Float, b))
    f_ab = np.asarray(bsdf.eval(m, N, wa, wb).x) / b[2]
    f_ba = np.asarray(bsdf.eval(m, N, wb, wa).x) / a[2]
    assert f_ab == pytest.approx(f_ba, rel=1e-4, abs=1e-6)


def test_delta_lobes_directions_and_weights():
    wi = Array3f(0.6, 0, 0.8)
    m = material(kr=1.0)
    bs = SurfaceBSDF(lobes_of({"kr": 1})).sample(m, N, wi, Float(0.5), Array2f(0.5, 0.5))
    assert bool(bs.delta[0]) and np.allclose([bs.wo[i][0] for i in range(3)], [-0.6, 0, 0.8])
    m = material(kt=1.0, eta=1.5)
    bsdf = SurfaceBSDF(lobes_of({"kt": 1}))
    # u1 near 1 picks transmission: Snell's law and the 1/eta^2 radiance factor.
    bs = bsdf.sample(m, N, wi, Float(0.999), Array2f(0.5, 0.5))
    wo = np.array([bs.wo[i][0] for i in range(3)])
    assert wo[2] < 0 and 0.6 == pytest.approx(1.5 * math.hypot(wo[0], wo[1]), rel=1e-5)
    assert float(bs.weight.x[0]) == pytest.approx(1 / 1.5**2, rel=1e-5)
    assert float(bs.eta[0]) == pytest.approx(1.5)
    # From inside past the critical angle: always reflected.
    inside = Array3f(0.9, 0, -math.sqrt(1 - 0.81))
    for u in (0.01, 0.5, 0.999):
        bs = bsdf.sample(m, N, inside, Float(u), Array2f(0.5, 0.5))
        assert float(bs.wo.z[0]) < 0 and float(bs.weight.x[0]) == pytest.approx(1.0)


def test_below_the_surface_is_black_for_opaque_lobes_seen_from_above():
    m = material(kd=0.5, ks=0.5)
    bsdf = SurfaceBSDF(lobes_of({"kd": 0.5, "ks": 0.5}))
    v = bsdf.eval(m, N, Array3f(0, 0, 1), Array3f(0.6, 0, -0.8))
    assert float(v.x[0]) == 0.0
    # Two-sided: seen from below, the lobe is mirrored.
    up = bsdf.eval(m, N, Array3f(0, 0.6, 0.8), Array3f(0.6, 0, 0.8))
    down = bsdf.eval(m, N, Array3f(0, 0.6, -0.8), Array3f(0.6, 0, -0.8))
    assert float(up.x[0]) == pytest.approx(float(down.x[0]))
    assert Bool  # type used by adapters


# ---- Schlick's 1994 BRDF (model="schlick") ----


class SchlickLobes(Lobes):
    def __init__(self, **kw):
        super().__init__(**kw)
        self.schlick = True


def schlick_material(r, kd=1.0, ks=0.0, color=(0.9, 0.5, 0.2)):
    m = material(kd=kd, ks=ks, color=color)
    m.schlick, m.roughness = Float(1.0), Float(r)
    return m


def schlick_adapters(r, theta_deg, ks=0.0):
    m = schlick_material(r, kd=1.0 - ks, ks=ks)
    bsdf = SurfaceBSDF(SchlickLobes(diffuse=True, phong=ks > 0))
    t = math.radians(theta_deg)
    wi = Array3f(math.sin(t), 0, math.cos(t))

    def sample(s):
        bs = bsdf.sample(m, N, wi, s[0], Array2f(s[1], s[2]))
        return mi.Vector3f(bs.wo), mi.Float(dr.select(bs.valid, 1.0, 0.0))

    def pdf(wo):
        return mi.Float(bsdf.pdf(m, N, wi, Array3f(wo)))

    return sample, pdf, m, bsdf, wi


@pytest.mark.parametrize("r", [0.05, 0.3, 1.0])
@pytest.mark.parametrize("theta", [0.0, 50.0, 85.0])
def test_schlick_sampling_matches_its_density_chi2(r, theta):
    sample, pdf, *_ = schlick_adapters(r, theta, ks=0.2)
    test = chi2.ChiSquareTest(domain=chi2.SphericalDomain(), sample_func=sample,
                              pdf_func=pdf, sample_dim=3, sample_count=400_000, seed=11,
                              res=201, ires=8)
    assert test.run(), test.messages


def _schlick_albedo(r, theta):
    *_, m, bsdf, wi = schlick_adapters(r, theta)
    m.color = Color3f(1.0)  # white: the largest albedo
    rng = np.random.default_rng(13)
    n = 400_000
    u = rng.random((3, n)).astype(np.float32)
    bs = bsdf.sample(m, N, wi, Float(u[0]), Array2f(Float(u[1]), Float(u[2])))
    w = np.asarray(bs.weight.x)
    return w.mean(), w.std() / math.sqrt(n)


@pytest.mark.parametrize("r", [0.01, 0.05, 0.3, 1.0])
@pytest.mark.parametrize("theta", [0.0, 45.0, 70.0, 85.0, 89.0])
def test_schlick_albedo_at_most_one(r, theta):
    mean, se = _schlick_albedo(r, theta)
    assert mean <= 1 + 5 * se


def test_schlick_is_reciprocal_and_coloured_where_light_arrives_head_on():
    m = schlick_material(0.2)
    bsdf = SurfaceBSDF(SchlickLobes(diffuse=True))
    rng = np.random.default_rng(17)
    a, b = rng.normal(size=(3, 500)), rng.normal(size=(3, 500))
    a[2], b[2] = np.abs(a[2]), np.abs(b[2])
    a /= np.linalg.norm(a, axis=0)
    b /= np.linalg.norm(b, axis=0)
    wa, wb = Array3f(*map(Float, a)), Array3f(*map(Float, b))
    f_ab = np.asarray(bsdf.eval(m, N, wa, wb).x) / b[2]
    f_ba = np.asarray(bsdf.eval(m, N, wb, wa).x) / a[2]
    assert f_ab == pytest.approx(f_ba, rel=1e-4, abs=1e-7)
    head_on = bsdf.eval(m, N, Array3f(0, 0, 1), Array3f(0, 0, 1))
    rgb = np.array([float(head_on[c][0]) for c in range(3)])
    assert rgb / rgb[0] == pytest.approx([1, 0.5 / 0.9, 0.2 / 0.9], rel=1e-5)
    grazing = bsdf.eval(m, N, Array3f(0.999, 0, 0.0447), Array3f(-0.999, 0, 0.0447))
    g = np.array([float(grazing[c][0]) for c in range(3)])
    assert g[2] / g[0] > 0.5  # towards white at grazing angles (Schlick's Fresnel)
