"""rtref's path tracer agrees with Mitsuba 3's ``path`` integrator, pixel by pixel.

Four scenes, each inside the subset that ``benchmarks/mitsuba_dict.py`` translates
exactly: ``scenes/bench-path.xml`` (diffuse spheres, a glass sphere, an area light, a
point light, a dim environment); diffuse spheres lit by an emitting sphere and a bright
environment only; ``scenes/glass-under-area-light.xml`` (a caustic); a mirror sphere and
a water sphere under a point light, in an environment whose refraction is 1.1 (the
mirror and ``ext_ior`` translations). Both renderers use ``max_depth = 6`` (the same
meaning in both), Russian roulette from 5 bounces, a box pixel filter and fixed seeds,
so every outcome is deterministic; the false-positive rates below are those the tests
would have with random seeds.

Estimates and their variances, per pixel and channel:

- rtref: ``film.image`` with ``film.variance``, the sample variance of the pixel's
  ``SPP`` rays over ``SPP`` (``SPP - 1`` degrees of freedom; rtref's stratified jitter
  makes the true variance smaller, so this errs toward passing).
- Mitsuba: ``REPLICAS`` independent renders (seeds 0 .. REPLICAS - 1) of
  ``SPP / REPLICAS`` samples each; their mean is Mitsuba's ``SPP``-sample image and the
  sample variance of the replicas over ``REPLICAS`` its variance (``REPLICAS - 1``
  degrees of freedom).

The test: for every pixel and channel, the difference over its standard error,
``z = (a - b) / sqrt(var_a + var_b)``, is referred to Student's t with the
Welch-Satterthwaite degrees of freedom (Welch's unequal-variance test), two-sided. Why t
and not the normal distribution: the variances are estimated (Mitsuba's from 64
replicas, so the combined degrees of freedom fall to ~63 where Mitsuba's variance
dominates), and at the per-comparison level that Sidak's correction asks for (1.1e-7
for 64 x 48 x 3 = 9216 comparisons: |z| = 5.31 for a normal) the tail of t with 63
degrees of freedom is 14 times the normal one (its critical |z| is 5.99), so a normal
reference would fail a true agreement far more often than stated.

Sidak's correction, ``alpha = 1 - (1 - FWER)^(1/m)`` over all ``m`` pixels and channels,
holds the whole test's false-positive rate at ``FWER``: exactly for independent
comparisons (the pixels are), conservatively for the three channels of a pixel
(positively dependent: the same paths). A pixel where neither renderer varies (a camera
ray that sees the environment, directly or by a mirror, has the same value on every
sample) has no standard error: there the two must agree within float32 rounding of the
sums (:data:`ABS_FLOOR` plus :data:`REL_FLOOR` of the value), and that floor is added to
every tolerance (measured: up to 5.5e-7 on such pixels).

The per-pixel test catches a localised difference (a wrong caustic, a shadow in the
wrong place); 8 x 8 block means and the whole image's mean (the same test on sums of
pixels) catch a small difference spread over many pixels, which the per-pixel test has
little power for. They are a second family with its own Sidak correction.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import t as student_t

import rtref
from rtref.rendering.render import render_result
from rtref.scene.description import Background, Camera, Light, Plane, Scene, Sphere, Transform
from rtref.scene.surface import Surface

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)

mi.set_variant("llvm_ad_rgb")

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
from mitsuba_dict import path_integrator, to_mitsuba_dict  # noqa: E402

W, H = 64, 48
SPP = 1024
REPLICAS = 64  # Mitsuba: independent renders of SPP / REPLICAS samples each
MAX_DEPTH = 6
BLOCK = 8  # pixels per side of a compared block
FWER = 1e-3  # family-wise false-positive rate, per test
ABS_FLOOR = 1e-6  # float32 rounding of a radiance sum, absolute ...
REL_FLOOR = 1e-5  # ... and relative to the larger of the two estimates


def diffuse_area_env_scene() -> Scene:
    """Diffuse spheres on a diffuse floor, lit by an emitting sphere and a uniform
    environment only (no point light, no specular surface)."""
    def ball(r, x, y, z, color, emission=None):
        return Sphere(radius=r, transform=Transform(position=(x, y, z)),
                      surface=Surface(color=color, emission=emission))

    s = Scene()
    s.objects = [
        Plane(transform=Transform(position=(0, 0, -1)), surface=Surface(color=(0.6,) * 3)),
        ball(0.8, 5.0, 0.9, -0.2, (0.8, 0.3, 0.2)),
        ball(0.6, 5.5, -1.0, -0.4, (0.85, 0.85, 0.85)),
        ball(0.4, 4.5, -0.3, 1.6, (0.5, 0.5, 0.5), emission=(8.0, 8.0, 7.0)),
    ]
    s.background = Background(color=(0.2, 0.25, 0.3))
    # Looking down by 21.6 degrees: the horizon (where the infinite plane and Mitsuba's
    # finite rectangle differ) is above the frame.
    s.camera = Camera(fov=50, transform=Transform(position=(-0.5, 0, 1), rotate=(0, 0.06, 0)))
    return s


def mirror_water_scene() -> Scene:
    """A mirror sphere and a water sphere (ior 1.33) beside a diffuse one, a point light
    and an environment whose refraction is 1.1 (the water's relative index is 1.33/1.1)."""
    s = Scene()
    s.objects = [
        Plane(transform=Transform(position=(0, 0, -1)), surface=Surface(color=(0.7,) * 3)),
        Sphere(radius=0.7, transform=Transform(position=(5.0, 1.0, -0.3)),
               surface=Surface(kr=1.0)),
        Sphere(radius=0.6, transform=Transform(position=(4.5, -0.8, -0.4)),
               surface=Surface(kt=1.0, ior=1.33)),
        Sphere(radius=1.0, transform=Transform(position=(7.0, 0.0, 0.0)),
               surface=Surface(color=(0.3, 0.5, 0.8))),
    ]
    s.lights = [Light(intensity=20.0, position=(3.0, 0.5, 4.0))]
    s.background = Background(color=(0.15, 0.15, 0.2), ior=1.1)
    s.camera = Camera(fov=50, transform=Transform(position=(-0.5, 0, 1), rotate=(0, 0.06, 0)))
    return s


SCENES = {
    "bench-path": lambda: rtref.load(ROOT / "scenes" / "bench-path.xml"),
    "diffuse-area-env": diffuse_area_env_scene,
    "glass-under-area-light": lambda: rtref.load(ROOT / "scenes" /
                                                 "glass-under-area-light.xml"),
    "mirror-water": mirror_water_scene,
}


@functools.cache
def renders(name: str) -> tuple[np.ndarray, ...]:
    """(rtref image, its variance, Mitsuba image, its variance), float64 (H, W, 3)."""
    scene = SCENES[name]()
    film = render_result(scene, integrator="path", spp=SPP, width=W, height=H, seed=7,
                         max_depth=MAX_DEPTH, aa="stochastic").film
    a = np.asarray(film.image, dtype=np.float64)
    var_a = np.asarray(film.variance, dtype=np.float64)

    spp_b = SPP // REPLICAS
    mscene = mi.load_dict(to_mitsuba_dict(scene, W, H, spp_b, path_integrator(MAX_DEPTH)))
    reps = np.stack([np.asarray(mi.render(mscene, spp=spp_b, seed=seed), dtype=np.float64)
                     for seed in range(REPLICAS)])
    b = reps.mean(axis=0)
    var_b = reps.var(axis=0, ddof=1) / REPLICAS
    return a, var_a, b, var_b


def welch_p(diff, var_a, q_a, var_b, q_b):
    """z, Welch-Satterthwaite degrees of freedom and two-sided p-values of ``diff``.

    ``var_*`` are the variances of the two means and ``q_* = var_*^2 / dof_*`` (for a sum
    of independent terms, the sum of the terms' ``var^2 / dof``), so that the degrees of
    freedom are ``(var_a + var_b)^2 / (q_a + q_b)``. NaN where both variances are zero.
    """
    v = var_a + var_b
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = v * v / (q_a + q_b)
        z = diff / np.sqrt(v)
        p = 2.0 * student_t.sf(np.abs(z), nu)
    return z, nu, np.where(v > 0, p, np.nan)


def sidak(m: int) -> float:
    """Per-comparison level that holds ``m`` independent comparisons at ``FWER``."""
    return -np.expm1(np.log1p(-FWER) / m)


def check(z, nu, p, diff, floor, where) -> None:
    """Fail on any comparison below Sidak's level that the float floor does not cover."""
    alpha = sidak(diff.size)
    bad = (np.nan_to_num(p, nan=1.0) < alpha) & (np.abs(diff) > floor)
    bad |= np.isnan(p) & (np.abs(diff) > floor)
    if np.any(bad):
        i = np.unravel_index(np.argmax(np.where(bad, np.abs(np.nan_to_num(z)), -1)), z.shape)
        raise AssertionError(
            f"{np.count_nonzero(bad)} of {diff.size} {where} differ beyond Sidak's level "
            f"{alpha:.2e} (FWER {FWER:g}); worst {i}: rtref - Mitsuba = {diff[i]:.4e}, "
            f"z = {z[i]:.2f}, dof {nu[i]:.0f}, p = {p[i]:.2e}")


@pytest.mark.statistical
@pytest.mark.parametrize("name", list(SCENES))
def test_pixels_agree(name):
    """Per pixel and channel: Welch's test, Sidak-corrected over all of them (module
    docstring)."""
    a, var_a, b, var_b = renders(name)
    diff = a - b
    z, nu, p = welch_p(diff, var_a, var_a**2 / (SPP - 1), var_b, var_b**2 / (REPLICAS - 1))
    floor = ABS_FLOOR + REL_FLOOR * np.maximum(np.abs(a), np.abs(b))
    check(z, nu, p, diff, floor, "pixel channels")


def block_stats(x: np.ndarray) -> np.ndarray:
    """(H, W, 3) -> (H/B, W/B, 3) sums over BLOCK x BLOCK pixels."""
    h, w, c = x.shape
    return x.reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, c).sum(axis=(1, 3))


@pytest.mark.statistical
@pytest.mark.parametrize("name", list(SCENES))
def test_block_means_agree(name):
    """The mean of every 8 x 8 block per channel and of the whole image per channel:
    Welch's test on sums of independent pixels (variances add; the Welch-Satterthwaite
    degrees of freedom from the summed ``var^2 / dof``), Sidak-corrected over the
    ``(W/8) (H/8) 3 + 3`` comparisons."""
    a, var_a, b, var_b = renders(name)
    sums = [block_stats, lambda x: x.sum(axis=(0, 1))[None, None, :]]
    parts = []
    for f in sums:
        n = BLOCK * BLOCK if f is block_stats else W * H
        diff = f(a - b) / n
        va, vb = f(var_a) / n**2, f(var_b) / n**2
        qa, qb = f(var_a**2 / (SPP - 1)) / n**4, f(var_b**2 / (REPLICAS - 1)) / n**4
        z, nu, p = welch_p(diff, va, qa, vb, qb)
        floor = ABS_FLOOR + REL_FLOOR * np.maximum(np.abs(f(a)), np.abs(f(b))) / n
        parts.append([x.ravel() for x in (z, nu, p, diff, floor)])
    z, nu, p, diff, floor = (np.concatenate(c) for c in zip(*parts, strict=True))
    check(z, nu, p, diff, floor, "block / image means")
