"""The path tracer against closed forms, furnaces and the Whitted integrator.

Statistical checks use fixed seeds (deterministic outcomes) and a z-test on the image
mean with the standard error from rtref's own per-pixel variance; the stated
false-positive rates are those of the tests had the seeds been random.
"""

import math
from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import at, scene_of, surface
from rtref.rendering.render import render_result
from rtref.scene.description import Sphere

SCENES = Path(__file__).parent.parent / "scenes"
# Two-sided z bound for a false-positive rate of 1e-4 per check.
Z = 3.89


def mean_and_se(scene, **options):
    r = render_result(scene, integrator="path", **options)
    img, var = np.asarray(r.film.image), np.asarray(r.film.variance)
    n = img[..., 0].size
    return img, img.mean(axis=(0, 1)), np.sqrt(var.sum(axis=(0, 1))) / n


@pytest.mark.parametrize("surf", [
    {"color": (1, 1, 1)}, {"kr": 1.0}, {"kt": 1.0},
    {"kt": 1.0, "ior": 1.33},
    {"color": (1, 1, 1), "kr": 0.3, "kt": 0.3}],
    ids=["diffuse", "mirror", "glass", "water", "mixture"])
def test_white_furnace(surf):
    """Lossless surfaces in a uniform white environment: radiance 1 everywhere."""
    s = scene_of(Sphere(radius=1, transform=at(3, 0, 0), surface=surface(**surf)),
                 background=(1, 1, 1))
    img, mean, se = mean_and_se(s, width=32, height=24, spp=64, max_depth=64, seed=1)
    assert np.isfinite(img).all()
    assert mean == pytest.approx(1.0, abs=float(Z * se.max()) + 1e-6)


def test_phong_furnace_loses_energy_off_normal_incidence():
    """The normalised modified Phong lobe is lossless only at normal incidence: in the
    furnace it stays below 1 (the spec's expectation of 1 does not hold for it)."""
    s = scene_of(Sphere(radius=1, transform=at(3, 0, 0),
                        surface=surface(ks=1.0, exponent=10)),
                 background=(1, 1, 1))
    img, mean, se = mean_and_se(s, width=32, height=24, spp=64, max_depth=64, seed=2)
    assert np.all(mean <= 1 + Z * se) and img.max() < 1.2


@pytest.mark.parametrize("D", [2, 3, 5, 40])
def test_closed_diffuse_sphere_with_a_point_light(D):
    """Inside a sphere of radius R, albedo rho, light I at the centre: the wall's radiance
    after at most D segments is rho I / (pi R^2) (1 - rho^(D-1)) / (1 - rho); D -> inf
    gives rho I / (pi R^2 (1 - rho))."""
    rho, I, R = 0.5, 10.0, 2.0
    s = scene_of(Sphere(radius=R, surface=surface(color=(rho,) * 3)), lights=[(I, (0, 0, 0))])
    img, mean, se = mean_and_se(s, width=16, height=12, spp=128, max_depth=D, seed=3)
    expect = rho * I / (math.pi * R * R) * (1 - rho ** (D - 1)) / (1 - rho)
    # Plus float32 rounding of the sums (D = 2 has no noise at all).
    assert mean == pytest.approx(expect, abs=float(Z * se.max()) + 2e-5 * expect)


def test_max_depth_one_sees_only_emitters():
    s = scene_of(Sphere(radius=0.5, transform=at(4, 0.8, 0),  # black: reflects nothing
                        surface=surface(emission=(2, 1, 0.5), color=(0, 0, 0))),
                 Sphere(radius=0.5, transform=at(4, -0.8, 0)), lights=[(10.0, (0, 0, 0))])
    one, two = (np.asarray(render_result(s, integrator="path", width=33, height=33,
                                         aa="none", max_depth=d).film.image) for d in (1, 2))
    assert one[16, 8] == pytest.approx([2, 1, 0.5]) and two[16, 8] == pytest.approx(one[16, 8])
    # The lit diffuse sphere (on the right) needs a second segment.
    assert one[16, 24].sum() == 0 and two[16, 24].sum() > 0


def test_area_light_irradiance_closed_form():
    """A small emitting sphere (radius a, radiance Le) seen from a point at distance d
    along the normal delivers E = pi Le (a/d)^2; a Lambertian floor of albedo rho shows
    rho Le (a/d)^2 directly below it (two segments)."""
    from rtref.scene.description import Camera, Plane, Transform

    a, d, Le, rho = 0.25, 2.0, 4.0, 0.5
    light = Sphere(radius=a, transform=at(0, 0, d), surface=surface(emission=(Le,) * 3))
    floor = Plane(surface=surface(color=(rho,) * 3))
    cam = Camera(fov=2, transform=Transform(position=(0, 0, d - 2 * a), rotate=(0, 0.25, 0)))
    # The camera sits between the floor and the light, looking down; the centre pixel's
    # rays all go through the point below the light (aa none), so no footprint averaging.
    s = scene_of(floor, light, camera=cam)
    r = render_result(s, integrator="path", width=9, height=9, spp=4096, max_depth=2,
                      seed=4, aa="none")
    L, var = np.asarray(r.film.image)[4, 4], np.asarray(r.film.variance)[4, 4]
    assert L == pytest.approx(rho * Le * (a / d) ** 2,
                              abs=float(Z * np.sqrt(var.max())) + 1e-6)


@pytest.mark.parametrize("name", ["1-transmission", "2-mirror", "3-highlight", "4-diffuse"])
def test_whitted_equals_the_path_tracers_whitted_subset(name):
    """Whitted (deterministic) against the path tracer restricted to Whitted's paths
    (unbiased), with the validation suite's comparison at false-positive rate 1e-3.

    A per-pixel z test on the path tracer's own variance failed for 5 of 12 seeds on
    1-transmission: a pixel whose rare Fresnel reflection was sampled few times has a low
    variance estimate (the trap rtref.validation.stats designs for); its variance floors
    keep the rate at alpha (0 of 48 scene-seed pairs measured), while a 1% change of
    Whitted's image is still found in every scene. Whitted's importance cutoff (1e-3 of a
    branch) is far below the noise at 512 spp."""
    from rtref.validation.stats import Estimate, compare

    scene = rtref.load(SCENES / f"{name}.xml")
    opts = dict(width=24, height=18, aa="none", max_depth=6)
    w = np.asarray(render_result(scene, integrator="whitted", **opts).film.image)
    r = render_result(scene, integrator="path", subset="whitted", spp=512, seed=5, **opts)
    path = Estimate(np.asarray(r.film.image), np.asarray(r.film.variance), 512)
    exact = Estimate(w, np.zeros_like(w), np.inf)
    c = compare(path, exact, alpha=1e-3, metrics=False)
    assert c.verdict == "same", (c.p_value, c.test)


def test_no_nan_with_small_and_distant_sphere_lights():
    """The cone density of a small, distant emitting sphere once overflowed to inf (1 -
    cos theta_max cancelled to 0) and turned MIS weights into NaN."""
    s = scene_of(Sphere(radius=0.01, transform=at(200, 0, 30),
                        surface=surface(emission=(1e6, 1e6, 1e6), color=(0, 0, 0))),
                 Sphere(radius=1, transform=at(4, 0, 0), surface=surface(ks=0.5)),
                 background=(0.1, 0.1, 0.1))
    img = np.asarray(render_result(s, integrator="path", width=32, height=24, spp=32,
                                   seed=9).film.image)
    assert np.isfinite(img).all()
    scene = rtref.load(SCENES / "bench-path.xml")
    img = np.asarray(render_result(scene, integrator="path", width=128, height=96, spp=16,
                                   seed=0).film.image)
    assert np.isfinite(img).all()


def test_mis_weights_stay_finite_for_huge_densities():
    """The power heuristic of densities beyond float32's square root of its range (a
    sphere light seen from far out on an infinite plane: 1 / (2 pi (1 - cos theta_max))
    passes 1e19 at a distance of 1e9 radii) is a weight, not NaN: a^2 / (a^2 + b^2) was
    inf / inf, one NaN sample in ~10^7 on a floor and a wall lit by an emitting
    sphere, a NaN pixel in every render of 64 x 48 at 4096 spp."""
    from rtref.core.backend import Float
    from rtref.integrators.common import mis_power

    a = Float([1e20, 1e20, 1.0, 0.0, 3.0, 1e30, 2.0])
    b = Float([1e20, 1.0, 1e20, 5.0, 4.0, 0.0, float("inf")])
    w = np.asarray(mis_power(a, b))
    assert np.allclose(w, [0.5, 1.0, 0.0, 0.0, 9 / 25, 1.0, 0.0], rtol=1e-6), w
