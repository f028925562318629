"""The photon integrator's light paths: eye paths through weak delta chains (no
throughput cutoff), the whole path's length (``max_depth`` counts eye and photon
segments together, as Mitsuba's does) and final gathering through mirrors.

References: a closed form by an independent NumPy ray caster (a chain of mirror
reflections inside a sphere), the integrating cavity's uniform radiance, and rtref's
path tracer where the scene has no point light (it is unbiased there).
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import at, scene_of, surface
from rtref.rendering.render import render_result
from rtref.scene.description import CSG, Camera, Sphere, Transform
from rtref.validation.references import camera_rays, hit_sphere

# ---- Eye paths through weak mirrors: a closed form ----
KR, LE_BRIGHT = 0.05, 100.0
EMITTER_C, EMITTER_R = np.array([0.51, -0.1, -0.14]), 0.18
CAM = (80.0, (-0.3, 0.1, 0.0), (0.0, 0.03, 0.05))


def weak_mirror_sphere():
    """A closed sphere (R = 1) whose wall is a weak mirror over a black diffuse base
    (k_r = 0.05), around a small black emitting sphere: the only light reaching the
    camera is ``Le k_r^n`` along a chain of ``n`` reflections that ends on the emitter.
    The photons and direct light land on black surfaces and add nothing."""
    wall = Sphere(radius=1.0, surface=surface(color=(0, 0, 0), kr=KR))
    lamp = Sphere(radius=EMITTER_R, transform=at(*EMITTER_C),
                  surface=surface(color=(0, 0, 0), emission=(LE_BRIGHT,) * 3))
    fov, pos, rot = CAM
    return scene_of(wall, lamp, camera=Camera(fov=fov, transform=Transform(position=pos,
                                                                          rotate=rot)))


def weak_mirror_closed_form(width, height, max_depth):
    """Pixel-centre radiance and the number of reflections before the emitter (-1:
    none within ``max_depth`` segments), by reflecting rays inside the unit sphere."""
    o, d = camera_rays(*CAM, width, height, 1)
    d = d[:, :, 0].reshape(-1, 3)
    o = np.broadcast_to(o, d.shape).copy()
    L, bounces = np.zeros(len(d)), np.full(len(d), -1)
    alive = np.ones(len(d), bool)
    for n in range(max_depth):  # segment n + 1
        t_lamp = hit_sphere(o, d, EMITTER_C, EMITTER_R, inside=False)
        t_wall = hit_sphere(o, d, (0, 0, 0), 1.0, inside=True)
        lit = alive & (t_lamp < t_wall)
        L[lit], bounces[lit] = LE_BRIGHT * KR**n, n
        alive &= ~lit
        p = o + t_wall[:, None] * d
        nrm = -p
        d = d - 2 * np.sum(d * nrm, 1)[:, None] * nrm
        o = p
    return L.reshape(height, width), bounces.reshape(height, width)


def test_eye_paths_through_weak_mirrors_are_not_cut_off():
    """Chains of up to 4 reflections (max_depth 5: Russian roulette, from 5 bounces on,
    never acts), each pixel deterministic at its centre: the image equals the closed form
    to float32 rounding. The eye pass once ended paths whose throughput fell below 1e-4,
    which drops every chain of 4 reflections (k_r^4 = 6e-6): those pixels were black."""
    W, H, D = 32, 24, 5
    expect, n = weak_mirror_closed_form(W, H, D)
    assert (n == 4).sum() >= 20 and (n == 0).sum() >= 20  # the test sees both
    img = np.asarray(render_result(weak_mirror_sphere(), integrator="photon", width=W,
                                   height=H, spp=1, aa="none", photons=2000, max_depth=D,
                                   seed=1).film.image)[..., 0]
    # Rays grazing the lamp's silhouette may differ between float32 and float64.
    close = np.abs(img - expect) <= 1e-4 * expect + 1e-9
    assert close.mean() > 0.98
    assert close[n == 4].mean() > 0.9


# ---- A mirror ball in an integrating cavity ----
RHO, LE = 0.5, 1.0


def mirror_in_cavity(fov=40.0):
    """A sphere of radius 2 minus one of radius 1 (the cavity: its wall diffuse ``rho``
    and emitting ``Le``, facing inward) around a mirror ball of radius 0.5 at the centre;
    the camera in the cavity looks at the ball, so it sees the wall through the mirror.
    The ball is lossless, so with unbounded depth the radiance is uniform, ``Le / (1 -
    rho)``, everywhere on the wall; a wall point sees the ball over a quarter of its
    cosine-weighted hemisphere (half-angle 30 degrees about its normal)."""
    outer = Sphere(radius=2.0, surface=surface(color=(0.3, 0.3, 0.3)))
    inner = Sphere(radius=1.0, surface=surface(color=(RHO,) * 3, emission=(LE,) * 3))
    ball = Sphere(radius=0.5, surface=surface(color=(0, 0, 0), kr=1.0))
    cam = Camera(fov=fov, transform=Transform(position=(-0.85, 0.05, 0.02)))
    return scene_of(outer, inner, CSG(op="difference", left_obj=outer, right_obj=inner),
                    ball, camera=cam)


def _mean(integrator, max_depth, seed=1, **kw):
    r = render_result(mirror_in_cavity(), integrator=integrator, width=8, height=8,
                      max_depth=max_depth, seed=seed, **kw)
    img = np.asarray(r.film.image)
    return float(img.mean()), float(np.sqrt(np.asarray(r.film.variance).sum()) / img.size)


@pytest.mark.parametrize("integrator, kw", [
    ("photon", dict(spp=4, photons=30_000, k=50, radius=0.3)),
    ("photon", dict(spp=2, photons=30_000, k=50, radius=0.3, final_gather=4)),
    ("sppm", dict(spp=8, photons=30_000, radius=0.3)),
])
def test_whole_path_length_through_a_mirror(integrator, kw):
    """max_depth 3 counts every segment: where the camera sees the wall through the
    ball (2 segments), only direct light is left for it (``L D S E``), no photon (nor a
    gather ray: with final gathering the gather vertex is the path's third). Photon paths
    once got max_depth - 1 segments whatever the eye side used: +19% (photon), +21%
    (SPPM) over the path tracer, unbiased here (no point light). Measured now: +0.04%
    (photon, se 0.6%), -0.7% (final gathering, se 0.9%), +1.2% (SPPM at 8 passes, its
    progressive bias: +0.5% at 24); the bound, 3% plus 4 of the path tracer's standard
    errors (0.07%), is >= 3 of the photon renders' standard errors."""
    ref, se = _mean("path", 3, spp=256)
    got, _ = _mean(integrator, 3, **kw)
    assert got == pytest.approx(ref, abs=0.03 * ref + 4 * se)


def test_final_gather_sees_the_wall_through_the_mirror():
    """With unbounded depth the cavity is uniform, ``Le / (1 - rho) = 2``. Gather rays
    that hit the ball (a quarter of a wall point's cosine-weighted hemisphere) once read
    the global map on the mirror, where no photon is stored: the gathered light (half of
    the total) lost a quarter: -6.8% measured (8 gather rays, 4 spp, 1e5 photons; -6.25%
    predicted). Following the mirror to the wall: +0.6% there, -0.8% (se 0.6%) at this
    test's budget; the bound, 3%, is 5 standard errors."""
    got, _ = _mean("photon", 64, spp=2, photons=30_000, k=50, radius=0.3, final_gather=4)
    assert got == pytest.approx(LE / (1 - RHO), rel=0.03)
