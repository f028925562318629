"""Anisotropic microfacets (Mitsuba's ``alpha_u`` / ``alpha_v``) of rtref's rough conductor
``k_g`` and rough dielectric ``k_q`` (rtref.materials.microfacet, rough_dielectric) against
Mitsuba's own ``roughconductor`` and ``roughdielectric``: eval and pdf in a tilted shading
frame of a given tangent, Beckmann's sampled directions against Mitsuba's for the same
random numbers, a chi-square test of the anisotropic sampler, the shading tangent of
rtref's hits against Mitsuba's ``sh_frame.s`` (sphere, rectangle, meshes with and without
UVs) and under bump and normal maps, the isotropic case against the isotropic code, the
reader, the converter, and the integrators on an anisotropic sphere. What would make
each fail is in its docstring."""

from __future__ import annotations

import numpy as np
import pytest

import rtref
from rtref.core.backend import Array2f, Array3f, Float, dr
from rtref.scene import SceneError
from rtref.scene.mitsuba_materials import RoughConductor, RoughDielectric
from rtref.scene.surface import Surface
from test_bsdf_mitsuba_lobes import GOLD, device, rgb_np
from test_bsdf_mitsuba_render import SENSOR
from test_mitsuba_reader import SCENES

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)

mi.set_variant("llvm_ad_rgb")
from mitsuba import chi2  # noqa: E402

# A tilted shading frame: the normal, the tangent (alpha_u's axis) and n x s.
FN = np.array([0.2, -0.3, 0.9]) / np.linalg.norm([0.2, -0.3, 0.9])
_s = np.cross(FN, [0.3, 0.9, 0.1])
FS = _s / np.linalg.norm(_s)
FT = np.cross(FN, FS)
BASIS = np.stack([FS, FT, FN])  # rows: local x, y, z in world space

CONDUCTOR = [("ggx", 0.05, 0.3), ("ggx", 0.4, 0.1), ("beckmann", 0.05, 0.3),
             ("beckmann", 0.5, 0.2)]
DIELECTRIC = [("ggx", 0.1, 0.4, 1.5), ("beckmann", 0.4, 0.15, 1.33)]


def v3(a):
    a = np.asarray(a, np.float32)
    return Array3f(a[:, 0], a[:, 1], a[:, 2])


def world(local):
    return np.asarray(local, np.float64) @ BASIS


def conductor_row(dist, au, av, ek=GOLD):
    bsdf, m, _ = device(Surface(kg=1.0, rough=RoughConductor(au, dist, ek[0], ek[1],
                                                             (1.0, 1.0, 1.0), av)))
    m.frame_s = Array3f(*map(float, FS))
    return bsdf, m


def dielectric_row(dist, au, av, eta):
    bsdf, m, _ = device(Surface(kq=1.0, rough_dielectric=RoughDielectric(au, dist, eta,
                                                                         True, av)))
    m.frame_s = Array3f(*map(float, FS))
    return bsdf, m


def mi_conductor(dist, au, av, ek=GOLD):
    return mi.load_dict({"type": "roughconductor", "distribution": dist,
                         "alpha_u": au, "alpha_v": av,
                         "eta": {"type": "rgb", "value": list(ek[0])},
                         "k": {"type": "rgb", "value": list(ek[1])}})


def mi_dielectric(dist, au, av, eta):
    return mi.load_dict({"type": "roughdielectric", "distribution": dist, "alpha_u": au,
                         "alpha_v": av, "int_ior": eta, "ext_ior": 1.0})


def mi_si(wi_local):
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*(np.asarray(wi_local, np.float32).T))
    si.sh_frame = mi.Frame3f(*(mi.Vector3f(*map(float, v)) for v in (FS, FT, FN)))
    return si


def mi_eval_pdf(b, wi, wo):
    si = mi_si(wi)
    mo = mi.Vector3f(*(np.asarray(wo, np.float32).T))
    mv = np.asarray(b.eval(mi.BSDFContext(), si, mo))
    mv = mv.T if mv.shape[0] == 3 else mv
    return mv, np.asarray(b.pdf(mi.BSDFContext(), si, mo), np.float64)


def sphere_dirs(n_t, n_p, lo=1.0, hi=179.0):
    """Local directions on a grid of theta (degrees) and phi, phi staggered."""
    t, p = np.meshgrid(np.radians(np.linspace(lo, hi, n_t)),
                       np.radians(np.linspace(0, 350, n_p)), indexing="ij")
    t, p = t.ravel(), p.ravel()
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)


def pairs(upper_only):
    hi = 88.0 if upper_only else 179.0
    a, b = sphere_dirs(8, 12, 1.0, hi), sphere_dirs(10, 11, 1.0, hi)  # none at 90
    i, j = np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij")
    return a[i.ravel()], b[j.ravel()]


@pytest.mark.parametrize("case", CONDUCTOR)
def test_conductor_value_and_density_are_mitsubas(case):
    """``f cos`` and the density against Mitsuba's anisotropic ``roughconductor`` in a
    tilted frame of tangent ``s`` (directions given in that frame). The density of
    Beckmann uses the exact Smith masking (Mitsuba's fit is within 0.35 %). Fails if
    alpha_u and alpha_v are swapped, the frame is not ``(s, n x s, n)``, the masking
    ignores the projected roughness or D is the isotropic one."""
    dist, au, av = case
    bsdf, m = conductor_row(dist, au, av)
    wi, wo = pairs(True)
    value, pdf = bsdf.eval_pdf(m, Array3f(*map(float, FN)), v3(world(wi)), v3(world(wo)))
    got, got_pdf = rgb_np(value), np.asarray(pdf, np.float64)
    mv, mp = mi_eval_pdf(mi_conductor(dist, au, av), wi, wo)
    big = mv[:, 0] > 1e-3
    assert np.count_nonzero(big) > 100
    assert np.allclose(got, mv, rtol=1e-3, atol=1e-5)
    assert np.allclose(got_pdf, mp, rtol=1e-3 if dist == "ggx" else 4e-3, atol=1e-5)


@pytest.mark.parametrize("case", DIELECTRIC)
def test_dielectric_value_and_density_are_mitsubas(case):
    """As the conductor's test, for ``roughdielectric`` over the whole sphere (reflection
    and transmission, ``wi`` from outside and inside). Fails for the same errors, and if
    the transmitted half vector is not taken in the anisotropic frame."""
    dist, au, av, eta = case
    bsdf, m = dielectric_row(dist, au, av, eta)
    wi, wo = pairs(False)
    value, pdf = bsdf.eval_pdf(m, Array3f(*map(float, FN)), v3(world(wi)), v3(world(wo)))
    got, got_pdf = rgb_np(value), np.asarray(pdf, np.float64)
    mv, mp = mi_eval_pdf(mi_dielectric(dist, au, av, eta), wi, wo)
    crossed = wi[:, 2] * wo[:, 2] < 0
    for side in (crossed, ~crossed):
        assert np.count_nonzero(got[side, 0] > 1e-3) >= 20
    assert np.allclose(got, mv, rtol=1e-3, atol=1e-5)
    assert np.allclose(got_pdf, mp, rtol=1e-3 if dist == "ggx" else 4e-3, atol=1e-5)


@pytest.mark.parametrize("which", ["conductor", "dielectric"])
def test_beckmann_samples_are_mitsubas_for_the_same_numbers(which):
    """Beckmann's visible-normal sampler is Mitsuba's construction step by step, so the
    same ``u`` gives Mitsuba's direction (in the tilted frame; the dielectric reflects
    where ``u1`` is below F, as Mitsuba). Fails if the stretch uses one alpha, swaps
    them, or the sampling frame is not the shading frame of tangent ``s``."""
    rng = np.random.default_rng(5)
    n = 4000
    u = rng.random((3, n)).astype(np.float32)
    wi = sphere_dirs(20, 20, 2.0, 80.0)
    wi = wi[rng.integers(0, len(wi), n)]
    if which == "conductor":
        bsdf, m = conductor_row("beckmann", 0.08, 0.4)
        b = mi_conductor("beckmann", 0.08, 0.4)
    else:
        bsdf, m = dielectric_row("beckmann", 0.08, 0.4, 1.5)
        b = mi_dielectric("beckmann", 0.08, 0.4, 1.5)
    bs = bsdf.sample(m, Array3f(*map(float, FN)), v3(world(wi)), Float(u[0]),
                     Array2f(Float(u[1]), Float(u[2])))
    ms, _ = b.sample(mi.BSDFContext(), mi_si(wi), mi.Float(u[0]),
                     mi.Point2f(mi.Float(u[1]), mi.Float(u[2])))
    got = np.stack([np.asarray(bs.wo[c], np.float64) for c in range(3)], -1) @ BASIS.T
    want = np.stack([np.asarray(ms.wo[c], np.float64) for c in range(3)], -1)
    ok = np.asarray(bs.valid) & (np.asarray(ms.pdf) > 0)
    assert ok.mean() > 0.8
    err = np.linalg.norm(got[ok] - want[ok], axis=1)
    assert np.quantile(err, 0.99) < 2e-3, np.quantile(err, [0.5, 0.99])


def _chi2(bsdf, m, wi, res=101, ires=8):
    n = Array3f(*map(float, FN))

    def sample(s):
        bs = bsdf.sample(m, n, wi, s[0], Array2f(s[1], s[2]))
        return mi.Vector3f(bs.wo), mi.Float(dr.select(bs.valid & ~bs.delta, 1.0, 0.0))

    def pdf(wo):
        return mi.Float(bsdf.pdf(m, n, wi, Array3f(wo)))

    return chi2.ChiSquareTest(domain=chi2.SphericalDomain(), sample_func=sample,
                              pdf_func=pdf, sample_dim=3, sample_count=300_000, seed=7,
                              res=res, ires=ires)


@pytest.mark.parametrize("which,dist", [("conductor", "ggx"), ("conductor", "beckmann"),
                                        ("dielectric", "ggx")])
def test_anisotropic_sampling_matches_its_density_chi2(which, dist):
    """Mitsuba's chi-square test at 1 % (fixed seed) of the anisotropic sampler against
    the density (which the eval test ties to Mitsuba's), ``wi`` 50 degrees off the
    normal in the tilted frame. Fails if the sampler's stretch and the density's ``D``
    or masking disagree (an alpha swapped in one, a frame turned in one)."""
    wi = v3(world([[np.sin(0.9) * np.cos(0.7), np.sin(0.9) * np.sin(0.7), np.cos(0.9)]]))
    if which == "conductor":
        bsdf, m = conductor_row(dist, 0.1, 0.4, ((0, 0, 0), (1, 1, 1)))
        test = _chi2(bsdf, m, wi)
    else:
        bsdf, m = dielectric_row(dist, 0.1, 0.4, 1.5)
        test = _chi2(bsdf, m, wi, ires=24)
    assert test.run(), test.messages


def test_equal_alphas_are_the_isotropic_lobe():
    """alpha_u == alpha_v through the anisotropic code gives the isotropic lobe's value
    and density (within float rounding; the reader keeps such files isotropic). Fails
    if the anisotropic formulas differ from the isotropic ones where they must agree."""
    wi, wo = pairs(True)
    for dist in ("ggx", "beckmann"):
        iso, mi_ = device(Surface(kg=1.0, rough=RoughConductor(0.3, dist, *GOLD)))[:2]
        bsdf, m = conductor_row(dist, 0.3, 0.3)
        a = bsdf.eval_pdf(m, Array3f(*map(float, FN)), v3(world(wi)), v3(world(wo)))
        b = iso.eval_pdf(mi_, Array3f(*map(float, FN)), v3(world(wi)), v3(world(wo)))
        assert np.allclose(rgb_np(a[0]), rgb_np(b[0]), rtol=1e-4, atol=1e-6)
        assert np.allclose(np.asarray(a[1]), np.asarray(b[1]), rtol=1e-4, atol=1e-6)


def test_a_missing_tangent_is_an_error_not_an_isotropic_lobe():
    """A row of an anisotropic scene evaluated without the hit's tangent raises, rather
    than quietly using the isotropic lobe. Fails if the tangent is optional."""
    bsdf, m = conductor_row("ggx", 0.1, 0.4)
    m.frame_s = None
    with pytest.raises(ValueError, match="tangent"):
        bsdf.eval_pdf(m, Array3f(*map(float, FN)), v3([FN]), v3([FN]))


# ---- The scene file: tangents, reader, converter, integrators ----

FILE = SCENES / "roughconductor-anisotropic.xml"


def _scene(swap=False):
    """The file, or with each anisotropic lobe's alpha_u and alpha_v swapped."""
    scene = rtref.load(FILE)
    if swap:
        for o in scene.objects:
            for lobe in (o.surface.rough, o.surface.rough_dielectric):
                if lobe is not None and lobe.alpha_v is not None:
                    lobe.alpha, lobe.alpha_v = lobe.alpha_v, lobe.alpha
    return scene


def test_hit_tangents_are_mitsubas_sh_frame_s():
    """The shading tangent of rtref's hits (rtref.materials.shading.shading_tangent of the
    hit's normal and dp/du) against Mitsuba's ``si.sh_frame.s`` for the same rays on the
    file's rectangle, rotated sphere, UV-mapped mesh and mesh without UVs (dp/du = p1 -
    p0 in Mitsuba, in a triangle group shared with meshes that have UVs). Fails if the
    tangent is any frame of the normal (coordinate_system), the sphere's rotation is not
    applied to dp/du, or a mesh without UVs gets degenerate UVs."""
    from rtref.device.scene import build
    from rtref.geometry.ray import Ray
    from rtref.materials.shading import shading_tangent

    dev = build(rtref.load(FILE), 8, 8)
    assert dev.shading.anisotropic and dev.shading.need_dp
    rng = np.random.default_rng(1)
    n = 20000
    o = np.array([0.0, 1.2, 4.0])
    d = rng.uniform([-1.6, -1.1, -1.0], [1.4, 0.3, 1.3], (n, 3)) - o
    d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
    hit = dev.geometry.intersect(Ray(v3(np.repeat([o], n, 0)), v3(d), Float(np.inf)),
                                 dr.full(dr.mask_t(Float), True, n), True, True)
    s = rgb_np(shading_tangent(hit.ns, hit.dp_du))
    ms = mi.load_file(str(FILE))
    si = ms.ray_intersect(mi.Ray3f(mi.Point3f(*map(float, o)),
                                   mi.Vector3f(*(mi.Float(d[:, c]) for c in range(3)))))
    want = np.stack([np.asarray(si.sh_frame.s[c], np.float64) for c in range(3)], -1)
    valid, mat = np.asarray(hit.valid), np.asarray(hit.material)
    assert np.array_equal(valid, np.asarray(si.is_valid()))
    assert len(np.unique(mat[valid])) == 4
    for k in np.unique(mat[valid]):
        sel = valid & (mat == k)
        # Mitsuba's anisotropic lobes are even in s, so its sign does not matter.
        assert np.abs(np.sum(s[sel] * want[sel], 1)).min() > 0.9999, k


def test_reader_values_and_refusals():
    """alpha_u, alpha_v of the file are read (alpha_v None where they are equal); Walter's
    sampler on an anisotropic rough dielectric is refused, located (textured alphas:
    tests/test_textured_weights.py). Fails if alpha_u and alpha_v are read swapped
    or the refusals go."""
    objs = rtref.load(FILE).objects
    assert (objs[1].surface.rough.alpha, objs[1].surface.rough.alpha_v) == \
        pytest.approx((0.05, 0.3))
    assert objs[1].surface.rough.distribution == "beckmann"
    assert (objs[2].surface.rough.alpha, objs[2].surface.rough.alpha_v) == \
        pytest.approx((0.4, 0.06))
    q = objs[3].surface.rough_dielectric
    assert (q.alpha, q.alpha_v, q.sample_visible) == (pytest.approx(0.05),
                                                      pytest.approx(0.3), True)
    same = rtref.loads(f"""<scene version="3.0.0"><shape type="sphere"><bsdf
        type="roughconductor"><float name="alpha_u" value="0.2"/><float name="alpha_v"
        value="0.2"/></bsdf></shape>{SENSOR}</scene>""")
    assert same.objects[0].surface.rough.alpha_v is None
    xml = f"""<scene version="3.0.0">
        <shape type="sphere"><bsdf type="roughdielectric"><float name="alpha_u" value="0.1"/>
            <float name="alpha_v" value="0.3"/><boolean name="sample_visible" value="false"/>
            </bsdf></shape>
        {SENSOR}</scene>"""
    with pytest.raises(SceneError) as e:
        rtref.loads(xml, base_dir=SCENES, source_name="q-aniso.xml")
    msg = str(e.value)
    assert "q-aniso.xml:2:" in msg and "sample_visible" in msg, msg


def test_converter_writes_alpha_u_and_alpha_v_back(tmp_path):
    """rtref -> Mitsuba XML -> rtref keeps the anisotropic lobes. Fails if the converter
    writes one alpha or swaps them."""
    from rtref.convert import write_mitsuba_xml

    scene = rtref.load(FILE)
    out = tmp_path / "aniso.xml"
    write_mitsuba_xml(scene, out)
    text = out.read_text()
    assert 'name="alpha_u"' in text and 'name="alpha_v"' in text
    back = rtref.load(out)
    for a, b in zip(scene.objects, back.objects, strict=True):
        assert a.surface.rough == b.surface.rough
        assert a.surface.rough_dielectric == b.surface.rough_dielectric


@pytest.mark.slow
def test_path_agrees_with_mitsuba_on_the_same_file():
    """rtref's path tracer against Mitsuba's on scenes/mitsuba/roughconductor-anisotropic.xml
    (compare at alpha 1e-3). Rejected with alpha_u and alpha_v swapped, and with the
    tangent of coordinate_system(n) in place of dp/du (both measured: p = 0)."""
    from helpers import mitsuba_file_estimate
    from rtref.validation.rejection import render_estimate
    from rtref.validation.stats import compare
    from test_mitsuba_reader import ALPHA

    test = render_estimate(rtref.load(FILE), seed=1, integrator="path", spp=256)
    c = compare(test, mitsuba_file_estimate(FILE, 32), alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)


SPHERE = (slice(18, 34), slice(6, 24))  # pixels on the aluminium sphere at 64 x 48


@pytest.mark.slow
def test_every_integrator_sees_the_anisotropy():
    """Over the aluminium sphere, Whitted's image agrees with the path tracer's paths of
    Whitted's kind (``subset``), the photon mapper's and SPPM's with the path tracer's,
    at least twice as well as with the lobes' alpha_u and alpha_v swapped (measured mean
    absolute differences: Whitted 0.0096 against 0.12, photon 0.063 against 0.18, SPPM
    0.053 against 0.16). Fails if an integrator's eye-path lobes differ from the path
    tracer's (which agrees with Mitsuba's, above), e.g. take another tangent: with
    coordinate_system(n) in Whitted's, SPPM's or the photon mapper's eye pass alone,
    0.11, 0.18, 0.17 against 0.09, 0.15, 0.16 (measured)."""
    from rtref.rendering.render import render_result

    kw = dict(width=64, height=48)

    def img(scene, integrator, seed, **extra):
        return np.asarray(render_result(scene, integrator=integrator, seed=seed, **kw,
                                        **extra).film.image)[SPHERE]

    whitted = img(_scene(), "path", 1, spp=128, subset="whitted")
    ref = img(_scene(), "path", 1, spp=128)
    for integrator, extra, want in (("whitted", dict(spp=4), whitted),
                                    ("photon", dict(spp=16, photons=200_000), ref),
                                    ("sppm", dict(spp=8, photons=100_000), ref)):
        good = np.abs(img(_scene(), integrator, 2, **extra) - want).mean()
        swapped = np.abs(img(_scene(True), integrator, 2, **extra) - want).mean()
        assert good < 0.5 * swapped, (integrator, good, swapped)


def test_the_primal_of_a_differentiable_render_is_the_plain_render():
    """The path replay (prb) renders the plain image of the file with a gradient on:
    it carries the tangent too. Fails if the replay's lobes differ from the path
    tracer's (an error if they lack the tangent)."""
    from helpers import assert_primal_is_plain

    assert_primal_is_plain(rtref.load(FILE))


MAPS = SCENES / "maps-anisotropic.xml"


def _mitsuba_bump_tangent(n0, s0, dp_du, ns):
    """NumPy transcription of Mitsuba 3.9.1's ``BumpMap::frame`` tangent: the bumped
    normal in the hit's frame ``(s0, n0 x s0, n0)``, then ``normalize(dp_du - n (n .
    dp_du))`` with the world ``dp_du`` as it stands, back to world space."""
    t0 = np.cross(n0, s0)
    nl = np.array([ns @ s0, ns @ t0, ns @ n0])
    sl = dp_du - nl * (nl @ dp_du)
    sl /= np.linalg.norm(sl)
    return sl[0] * s0 + sl[1] * t0 + sl[2] * n0


def test_mapped_tangents_are_mitsubas_formulas():
    """rtref.materials.shading.mapped_tangent against a NumPy transcription of Mitsuba
    3.9.1's bumpmap tangent (random hit frames, dp/du off the shading plane as on a
    smooth mesh, and bumped normals) and its normalmap tangent (s0 made normal to the
    mapped normal). Fails if the bump tangent is dp/du made normal to the bumped normal
    (max error 1.73) or the normal map's is built from dp/du instead of s0 (1.65)."""
    from rtref.materials.shading import mapped_tangent, shading_tangent

    rng = np.random.default_rng(5)
    n = 64
    n0 = rng.normal(size=(n, 3))
    n0 /= np.linalg.norm(n0, axis=1, keepdims=True)
    dp_du = rng.normal(size=(n, 3)) * [1.0, 2.0, 0.5]
    ns = n0 + 0.4 * rng.normal(size=(n, 3))
    ns /= np.linalg.norm(ns, axis=1, keepdims=True)

    def vec(a):
        return Array3f(*(Float(np.ascontiguousarray(a[:, k])) for k in range(3)))

    s0 = shading_tangent(vec(n0), vec(dp_du))
    s0_np = np.stack([np.asarray(c) for c in s0], axis=1)
    bump = mapped_tangent(vec(n0), s0, vec(dp_du), vec(ns), False)
    normal = mapped_tangent(vec(n0), s0, vec(dp_du), vec(ns), True)
    want_bump = np.stack([_mitsuba_bump_tangent(n0[i], s0_np[i], dp_du[i], ns[i])
                          for i in range(n)])
    want_normal = s0_np - ns * np.sum(ns * s0_np, axis=1, keepdims=True)
    want_normal /= np.linalg.norm(want_normal, axis=1, keepdims=True)
    got_bump = np.stack([np.asarray(c) for c in bump], axis=1)
    got_normal = np.stack([np.asarray(c) for c in normal], axis=1)
    np.testing.assert_allclose(got_bump, want_bump, atol=2e-5)
    np.testing.assert_allclose(got_normal, want_normal, atol=2e-5)


@pytest.mark.slow
def test_path_agrees_with_mitsuba_under_bump_and_normal_maps():
    """rtref's path tracer against Mitsuba's on scenes/mitsuba/maps-anisotropic.xml
    (anisotropic lobes under a bumpmap and a normalmap; compare at alpha 1e-3). Rejected
    with the bump tangent dp/du made normal to the bumped normal (measured: p = 1e-48,
    relative MSE 0.09). The normal map's tangent from dp/du instead of s0 is not
    resolved here (p = 1.0: on this mesh the two differ little); the formula test above
    guards it."""
    from helpers import mitsuba_file_estimate
    from rtref.validation.rejection import render_estimate
    from rtref.validation.stats import compare
    from test_mitsuba_reader import ALPHA

    test = render_estimate(rtref.load(MAPS), seed=1, integrator="path", spp=256)
    c = compare(test, mitsuba_file_estimate(MAPS, 32), alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)
