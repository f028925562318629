"""rtref's Whitted integrator agrees with Mitsuba 3's ``direct`` on a diffuse scene.

On ``scenes/bench-diffuse.xml`` (matte spheres and floor, two point lights, black
background) both integrators estimate the same image, direct light from point lights, so
their renders may differ by noise only. The scene goes to Mitsuba through the small
translation in ``benchmarks/mitsuba_dict.py`` (box filter, independent sampler, ``direct``
with one emitter sample and no BSDF sample: a BSDF sample can never hit a point light).
"""

from __future__ import annotations

import sys
from pathlib import Path
from statistics import NormalDist

import numpy as np
import pytest

import rtref
from rtref.rendering.render import render_result
from rtref.scene.description import Camera, Light, Scene, Sphere, Transform
from rtref.scene.surface import Surface

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)

mi.set_variant("llvm_ad_rgb")

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
from mitsuba_dict import to_mitsuba_dict  # noqa: E402

SCENE = ROOT / "scenes" / "bench-diffuse.xml"
W, H = 64, 48
SPP = 64
REPLICAS = 8  # Mitsuba: independent renders of SPP / REPLICAS samples each
BLOCK = 8  # pixels per side of a compared block
FALSE_POSITIVE_RATE = 1e-4  # of the whole test (Bonferroni over all comparisons)


def mitsuba_render(scene: Scene, width: int, height: int, spp: int, seed: int) -> np.ndarray:
    d = to_mitsuba_dict(scene, width, height, spp)
    d["integrator"] = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}
    return np.asarray(mi.render(mi.load_dict(d), spp=spp, seed=seed), dtype=np.float64)


def block_sum(x: np.ndarray) -> np.ndarray:
    """(H, W, 3) -> (H/B, W/B, 3) sums over BLOCK x BLOCK pixels."""
    h, w, c = x.shape
    return x.reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, c).sum(axis=(1, 3))


@pytest.mark.statistical
def test_block_means_agree_within_their_standard_errors():
    """Each 8x8 block's mean, per channel (144 comparisons), and the whole image's mean
    per channel (3 more) agree within z standard errors of their difference, with z set
    so that the test fails by chance with probability at most 1e-4 (two-sided normal
    tails, Bonferroni over the 147 comparisons: z = 4.97).

    Variances: rtref's ``film.variance`` (the sample variance of a pixel's 64 rays over
    64; rtref's stratified jitter makes the true variance smaller, so this errs toward
    passing) plus Mitsuba's, estimated from the spread of 8 independent 8-spp renders
    (seeds 0-7; their average is Mitsuba's 64-spp image). Pixels are independent, so a
    block's variance is the sum of its pixels' over the pixel count squared. Seeds are
    fixed, so the test is deterministic. A block where neither image varies (the black
    sky) must agree to float precision.
    """
    scene = rtref.load(SCENE)
    film = render_result(scene, integrator="whitted", aa="stochastic", spp=SPP, width=W,
                         height=H, seed=0).film
    a = np.asarray(film.image, dtype=np.float64)
    var_a = np.asarray(film.variance, dtype=np.float64)

    reps = np.stack([mitsuba_render(scene, W, H, SPP // REPLICAS, seed)
                     for seed in range(REPLICAS)])
    b = reps.mean(axis=0)
    var_b = reps.var(axis=0, ddof=1) / REPLICAS

    n = BLOCK * BLOCK
    diff = block_sum(a - b) / n
    se = np.sqrt(block_sum(var_a + var_b)) / n
    whole_diff = (a - b).mean(axis=(0, 1))
    whole_se = np.sqrt((var_a + var_b).sum(axis=(0, 1))) / (W * H)

    m = diff.size + whole_diff.size
    z = NormalDist().inv_cdf(1.0 - FALSE_POSITIVE_RATE / (2 * m))
    tol = z * se + 1e-6
    worst = np.unravel_index(np.argmax(np.abs(diff) / tol), diff.shape)
    assert np.all(np.abs(diff) <= tol), (
        f"block {worst[:2]} channel {worst[2]}: rtref - Mitsuba = {diff[worst]:.3e}, "
        f"tolerance {tol[worst]:.3e} ({z:.2f} standard errors)")
    assert np.all(np.abs(whole_diff) <= z * whole_se + 1e-6), (
        f"image means differ: rtref {a.mean(axis=(0, 1))}, Mitsuba {b.mean(axis=(0, 1))}, "
        f"standard error {whole_se}")


def _centroid(img: np.ndarray) -> tuple[float, float]:
    """(row, column) of the pixels that see something."""
    rows, cols = np.nonzero(np.asarray(img).sum(axis=-1) > 0)
    assert rows.size > 0, "the sphere is not in the image"
    return float(rows.mean()), float(cols.mean())


@pytest.mark.parametrize(("offset", "where"), [((0.0, 1.5, 0.0), "left"),
                                               ((0.0, 0.0, 1.0), "top")])
def test_image_orientation_matches(offset, where):
    """A sphere at +y of a tilted camera is in the image's left half and one at +z in the
    top half, in both renderers (the scene format's frame, Mitsuba's ``to_world``)."""
    cam = Camera(fov=60, transform=Transform(position=(0.5, -0.2, 0.3),
                                             rotate=(0.05, 0.03, 0.1)))
    R = cam.transform.rotation_matrix()
    centre = np.array(cam.transform.position) + R @ (np.array([5.0, 0, 0]) + offset)
    scene = Scene(objects=[Sphere(radius=0.5, transform=Transform(position=tuple(centre)),
                                  surface=Surface(color=(0.5, 0.5, 0.5)))],
                  lights=[Light(intensity=20.0, position=cam.transform.position)],
                  camera=cam)
    w, h = 32, 24
    ours = np.asarray(render_result(scene, integrator="whitted", aa="none", width=w,
                                    height=h).film.image)
    theirs = mitsuba_render(scene, w, h, 4, 0)
    for name, img in (("rtref", ours), ("Mitsuba", theirs)):
        row, col = _centroid(img)
        if where == "left":
            assert col < w / 2 - 4 and abs(row - h / 2) < 2, (name, row, col)
        else:
            assert row < h / 2 - 4 and abs(col - w / 2) < 2, (name, row, col)
