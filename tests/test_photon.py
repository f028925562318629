"""Photon tracing and stochastic progressive photon mapping."""

import math
from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import at, scene_of, surface
from rtref.device.scene import build
from rtref.photon.trace import CAUSTIC, DIRECT, INDIRECT, trace_photons
from rtref.rendering.render import render_result
from rtref.scene.description import Camera, Light, Plane, Sphere, Transform

# The power bookkeeping (emitted = absorbed + escaped + truncated within noise, and the
# closed sphere's absorbed share) is tested in test_photon_bookkeeping.py.


def test_photon_kinds_follow_their_paths():
    """A light above a mirror sphere over a floor: DIRECT where the floor is lit, CAUSTIC
    only after the mirror, INDIRECT only after a smooth bounce."""
    s = scene_of(Sphere(radius=1, transform=at(0, 0, 1), surface=surface(kr=1.0)),
                 Plane(surface=surface(color=(0.5, 0.5, 0.5))), lights=[(10.0, (0, 3, 4))])
    ph, _ = trace_photons(build(s, 8, 8), 50_000, seed=1, max_depth=4)
    kinds = np.bincount(np.asarray(ph.kind), minlength=3)
    assert kinds[DIRECT] > 0 and kinds[CAUSTIC] > 0 and kinds[INDIRECT] > 0
    # Direct photons carry the light's power per photon: 4 pi I / N.
    direct = np.asarray(ph.power[0])[np.asarray(ph.kind) == DIRECT]
    assert direct == pytest.approx(4 * math.pi * 10.0 / 50_000, rel=1e-5)


def test_colour_filters_photon_power():
    """The report's bug: photons ignored surface colours. Between a red floor and a black
    ceiling, the photons that bounced (INDIRECT) carry red power only."""
    ceiling = Plane(transform=at(0, 0, 2, rotate=(0.5, 0, 0)), surface=surface(color=(0, 0, 0)))
    s = scene_of(Plane(surface=surface(color=(0.9, 0.0, 0.0))), ceiling,
                 lights=[(10.0, (0, 0, 1))])
    ph, _ = trace_photons(build(s, 8, 8), 50_000, seed=2, max_depth=3)
    ind = np.asarray(ph.kind) == INDIRECT
    power = np.stack([np.asarray(ph.power[c]) for c in range(3)], 1)[ind]
    assert power[:, 0].sum() > 0 and power[:, 1].sum() == 0 and power[:, 2].sum() == 0


def caustic_scene():
    """The report's test 10 with a black sphere (no interreflection off it), the camera
    looking straight down at a floor point the sphere shadows from the light but the
    light's mirror image reaches."""
    # Looking down at 45 degrees from the +x side, clear of the sphere.
    cam = Camera(fov=1, transform=Transform(position=(5.8, -0.65, -0.2),
                                            rotate=(0, 0.125, 0.5)))
    s = scene_of(Sphere(radius=0.6, transform=at(5, 0, -0.2), surface=surface(color=(0, 0, 0))),
                 Plane(transform=at(0, -1.6, 0, rotate=(-0.25, 0, 0)),
                       surface=surface(kr=1.0)),
                 Plane(transform=at(0, 0, -1), surface=surface(color=(0.7, 0.7, 0.7))),
                 camera=cam)
    s.lights = [Light(intensity=20.0, position=(5, 0, 3))]
    # The floor point (5, -0.65, -1); the light's mirror image is at (5, -3.2, 3):
    # d^2 = 2.55^2 + 4^2, cos = 4 / d.
    d2 = 2.55**2 + 4**2
    return s, 0.7 / math.pi * 20.0 * (4 / math.sqrt(d2)) / d2


def test_caustic_shadow_is_lit_by_the_mirror_sppm():
    """Path length 3 (L S D E) is all the light there; SPPM converges to it.

    Few photons reach the spot: about 380 of 10^6 land within 0.2 of it (measured), so
    24 passes of 4 x 10^5 photons gather ~2500 in all while the radius shrinks, a relative
    standard error of ~2-3%; the bound is 10% (3.5 sigma). The 3% check at more photons
    is the validation suite's."""
    s, expect = caustic_scene()
    r = render_result(s, integrator="sppm", width=3, height=3, spp=24, photons=400_000,
                      radius=0.2, max_depth=3, aa="none", seed=1)
    L = np.asarray(r.film.image)[1, 1]
    assert L == pytest.approx([expect] * 3, rel=0.10)
    # The path tracer cannot see it from a point light: black.
    p = np.asarray(render_result(s, integrator="path", width=3, height=3, spp=16,
                                 max_depth=3, aa="none").film.image)[1, 1]
    assert p == pytest.approx(0.0)


# One SPPM render's image mean at the settings below spreads by this share of it from
# seed to seed (measured over seeds 0-7: 3.2 %; its film has no variance to read). The
# camera passes set it: 6 passes of 60k photons spread by 9-10 %, more than the bound
# of 5 % plus the path tracer's noise alone, which seed 2 met by chance.
SPPM_SPREAD = 0.035


def test_sppm_agrees_with_the_path_tracer_on_a_diffuse_box():
    """Image means within SPPM's measured bias (a few percent after a few passes) plus
    4 standard errors of the difference: the path tracer's and SPPM's own noise."""
    from pathlib import Path

    scene = rtref.load(Path(__file__).parent.parent / "scenes" / "11-cornell-area.xml")
    opts = dict(width=24, height=18, max_depth=5, seed=2)
    sp = np.asarray(render_result(scene, integrator="sppm", spp=24, photons=5_000,
                                  radius=0.25, **opts).film.image).mean((0, 1))
    r = render_result(scene, integrator="path", spp=512, **opts)
    pt = np.asarray(r.film.image).mean((0, 1))
    se = np.sqrt(np.asarray(r.film.variance).sum((0, 1))) / (24 * 18)
    se = np.sqrt(se**2 + (SPPM_SPREAD * pt) ** 2)
    assert sp == pytest.approx(pt, abs=float(0.05 * pt.max() + 4 * se.max()))


def _photon_caustic(photons, k, seeds):
    s, expect = caustic_scene()
    vals = [np.asarray(render_result(s, integrator="photon", width=3, height=3, spp=1,
                                     photons=photons, k=k, radius=0.3, max_depth=3,
                                     aa="none", seed=seed).film.image)[1, 1, 0] / expect
            for seed in seeds]
    return np.mean(vals), np.std(vals, ddof=1) / np.sqrt(len(vals))


@pytest.mark.slow
def test_photon_map_caustic_error_falls_as_photons_grow():
    """The caustic map's estimate in the report's lit shadow, averaged over independent
    photon maps (one k-nearest estimate has ~1/sqrt(k) noise). Measured: 2e5 photons,
    k = 50: 0.86 +- 0.03 of the closed form (the disc of 50 photons reaches the edge of
    the caustic); 8e5, k = 100: 0.97 +- 0.04."""
    small, _ = _photon_caustic(200_000, 50, range(4))
    large, se = _photon_caustic(800_000, 100, range(4))
    assert abs(large - 1) < abs(small - 1)
    assert abs(large - 1) < 0.05 + 3 * se


def test_photon_mapping_agrees_with_the_path_tracer_on_a_diffuse_box():
    from pathlib import Path

    scene = rtref.load(Path(__file__).parent.parent / "scenes" / "cornell-diffuse.xml")
    opts = dict(width=24, height=18, max_depth=6, seed=3)
    rp = render_result(scene, integrator="photon", spp=16, photons=100_000, k=30,
                       radius=0.3, **opts)
    pm = np.asarray(rp.film.image).mean((0, 1))
    r = render_result(scene, integrator="path", spp=256, **opts)
    pt = np.asarray(r.film.image).mean((0, 1))
    # Both renders' noise: at 2 spp one camera sample more or less on the lamp's outline
    # moved the photon image's mean by 4.5 % (one render's spread was ~9 %).
    se = np.sqrt(np.asarray(r.film.variance).sum((0, 1))
                 + np.asarray(rp.film.variance).sum((0, 1))) / (24 * 18)
    # The photon estimate's bias (blur) at these settings is a few percent.
    assert pm == pytest.approx(pt, abs=float(0.05 * pt.max() + 4 * se.max()))


@pytest.mark.parametrize("cloud", ["cube", "plane", "duplicates"])
def test_knn_equals_scipy(cloud):
    """The photon maps' k nearest neighbours against SciPy's cKDTree (brute-force-exact
    reference), on the point sets that matter: a volume, a floor, exact duplicates."""
    from scipy.spatial import cKDTree

    from rtref.core.backend import Array3f, Float, dr
    from rtref.photon.kdtree import KDTree
    from rtref.photon.knn import knn

    rng = np.random.default_rng(0)
    P = {"cube": rng.random((20000, 3)),
         "plane": np.c_[rng.random((20000, 2)), np.zeros(20000)],
         "duplicates": np.repeat(rng.random((2000, 3)), 10, axis=0)}[cloud].astype(np.float32)
    tree = KDTree.build(Array3f(*(Float(P[:, i].copy()) for i in range(3))))
    Q = rng.random((2000, 3)).astype(np.float32)
    for k, r in ((1, np.inf), (30, 0.05), (30, np.inf)):  # each k is its own kernel
        nb = knn(tree, Array3f(*(Float(Q[:, i].copy()) for i in range(3))), k, r)
        dr.eval(nb.d2, nb.count)  # one kernel, not one per slot read
        d2 = np.stack([np.asarray(x) for x in nb.d2], 1)
        count = np.asarray(nb.count)
        mine = np.sort(np.where(np.arange(k)[None, :] < count[:, None], d2, np.inf), 1)
        ref, _ = cKDTree(P).query(Q, k=k, distance_upper_bound=r)
        ref = np.asarray(ref).reshape(len(Q), k)
        assert np.array_equal(np.isfinite(mine), np.isfinite(ref))
        fin = np.isfinite(ref)
        assert np.sqrt(mine[fin]) == pytest.approx(ref[fin], abs=1e-5)


@pytest.mark.parametrize("cone", [False, True])
def test_photon_estimate_of_uniform_irradiance(cone):
    """A floor under a distant, strong point light has irradiance
    E = I h / (h^2 + x^2)^(3/2), nearly uniform over a photon disc; the map of its direct
    photons estimates L = rho/pi E with either filter's normalisation. 64 queries on a grid
    8 apart, farther than a disc's diameter (k = 100: radius 3.2 - 3.6), so their errors are
    independent: ~10 % each, 0.6 % for the mean over 4 independent maps; bound 2 %.
    (Queries within 2 of the origin shared most of their photons: the mean of 4 maps
    spread by ~3 %, and the old bound of 4 % hid it only while neighbouring photons drew
    correlated numbers.)"""
    from rtref.core.backend import Array3f, Bool, Color3f, Float
    from rtref.materials.bsdf import SurfaceBSDF
    from rtref.materials.surface import Material
    from rtref.photon.estimate import PhotonMap

    h, I, rho = 100.0, 2e5, 0.5
    s = scene_of(Plane(surface=surface(color=(rho,) * 3)))
    s.lights = [Light(intensity=I, position=(0, 0, h))]
    dev = build(s, 4, 4)
    fx = dev.effects
    m = Material(Color3f(rho), Float(1.0), Float(0.0), Float(0.0), Float(0.0), Float(0.0),
                 Float(1.0), Color3f(0.0), Float(0.0), Float(1.0))
    g = np.arange(-28.0, 29.0, 8.0)
    q = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2).astype(np.float32)
    E = I * h / (h * h + (q.astype(np.float64) ** 2).sum(1)) ** 1.5
    p = Array3f(Float(q[:, 0]), Float(q[:, 1]), Float(np.zeros(64, np.float32)))
    n = Array3f(0.0, 0.0, 1.0)
    vals = []
    for seed in range(4):
        photons, _ = trace_photons(dev, 400_000, seed=seed, max_depth=1)
        pm = PhotonMap(photons, (DIRECT,))
        L = pm.radiance(SurfaceBSDF(fx), m, n, n, p, Array3f(0.0, 0.0, 1.0), 100, 5.0,
                        Bool(True), cone)
        vals.append(np.mean(np.asarray(L.x) / (rho / math.pi * E)))
    assert np.mean(vals) == pytest.approx(1.0, rel=0.02)


def test_a_separate_caustic_pass_estimates_the_same_caustic():
    """--caustic-photons: the caustic map from its own pass (powers divided by its own
    count) agrees with the shared pass's, and has more photons to work with."""
    from rtref.integrators.photon_mapping import PhotonMaps
    from rtref.rendering.options import Options

    s, _ = caustic_scene()
    dev = build(s, 3, 3)
    shared = PhotonMaps(dev, Options(photons=100_000, max_depth=3), seed=1)
    apart = PhotonMaps(dev, Options(photons=100_000, max_depth=3,
                                   caustic_photons=400_000), seed=1)
    assert apart.caustic.size > 3 * shared.caustic.size
    total = [float(np.asarray(m.caustic.photons.power[0], dtype=np.float64).sum())
             for m in (shared, apart)]
    # Caustic power arriving on the floor is a fixed fraction of the emitted power.
    assert total[1] == pytest.approx(total[0], rel=0.1)


# Direct light from emitters not sampled by area (found by BSDF sampling only) is checked
# on a CSG emitter in test_photon_emitters.py (test_csg_integrating_shell, max_depth 2):
# emitting planes, where it was checked before, are now refused by the photon passes.


def test_sppm_sees_diffuse_light_in_a_mixed_mirror():
    """2-mirror's sphere is a mirror (0.9) over a diffuse base (0.1): SPPM's camera path
    must choose one of the two per path. It once made the visible point *and* followed
    the mirror, so the diffuse surfaces seen in the mirror got no visible point: the image
    was 20% darker than photon mapping's (found by the validation suite). The two agree
    within their density-estimation biases (measured +1.8% and +3.0% against the path
    tracer, which lacks the point-light caustics), so a 5% bound catches the bug."""
    scene = rtref.load(Path(__file__).parent.parent / "scenes" / "2-mirror.xml")
    kw = dict(width=32, height=24, seed=1)
    ph = render_result(scene, integrator="photon", spp=8, photons=100_000, **kw)
    sp = render_result(scene, integrator="sppm", spp=24, photons=50_000, **kw)
    ratio = np.asarray(sp.film.image).mean() / np.asarray(ph.film.image).mean()
    assert ratio == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("integrator,extra", [("photon", dict(spp=8, photons=100_000)),
                                              ("sppm", dict(spp=8, photons=30_000))])
def test_flux_is_not_compressed_by_refraction(integrator, extra):
    """A white furnace with a diffuse + glass sphere (lossless, so L = 1 on it). Photons
    once took the camera paths' radiance compression (eta_i/eta_t)^2 at refraction, so
    the light inside the glass was 1/eta^2 too weak: 0.87 (photon), 0.85 (SPPM); found by
    the validation suite. Measured now 0.990 and 0.996 at larger budgets (the k-nearest
    estimate's bias); 4% separates the two with room for this budget's noise."""
    scene = rtref.loads(
        '<scene><camera fov="30"><position x="-5" y="0" z="0"/></camera>'
        '<background><color r="1" g="1" b="1"/></background><sphere radius="1">'
        '<surface refractionamount="0.5" refraction="1.5"><color r="1" g="1" b="1"/>'
        '</surface></sphere></scene>')
    img = render_result(scene, integrator=integrator, width=32, height=24, max_depth=64,
                        seed=2, **extra).film.image
    assert float(np.asarray(img)[8:16, 12:20].mean()) == pytest.approx(1.0, abs=0.04)
