"""Photon tracing and stochastic progressive photon mapping."""

import math

import numpy as np
import pytest

import rtref
from helpers import at, scene_of, surface
from rtref.device import build
from rtref.photon.trace import CAUSTIC, DIRECT, INDIRECT, trace_photons
from rtref.rendering import render_result
from rtref.scene.description import Camera, Light, Plane, Sphere, Transform


@pytest.mark.parametrize("name", ["11-cornell-area", "11-cornell-point",
                                  "glass-under-area-light", "default"])
def test_power_bookkeeping(name):
    """Per channel: absorbed + escaped + truncated = emitted (relative 1e-4)."""
    from pathlib import Path

    scene = rtref.load(Path(__file__).parent.parent / "scenes" / f"{name}.xml")
    photons, st = trace_photons(build(scene, 8, 8), 20_000, seed=3)
    total = st.absorbed + st.escaped + st.truncated
    assert total == pytest.approx(st.emitted, rel=1e-4)
    assert st.stored == len(photons) > 0


def test_photon_kinds_follow_their_paths():
    """A light above a mirror sphere over a floor: DIRECT where the floor is lit, CAUSTIC
    only after the mirror, INDIRECT only after a smooth bounce."""
    s = scene_of(Sphere(radius=1, transform=at(0, 0, 1), surface=surface(reflection=1.0)),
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
                       surface=surface(reflection=1.0)),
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


def test_sppm_agrees_with_the_path_tracer_on_a_diffuse_box():
    """Image means within SPPM's measured bias (a few percent after a few passes) plus
    the path tracer's noise (4 standard errors)."""
    from pathlib import Path

    scene = rtref.load(Path(__file__).parent.parent / "scenes" / "11-cornell-area.xml")
    opts = dict(width=24, height=18, max_depth=5, seed=2)
    sp = np.asarray(render_result(scene, integrator="sppm", spp=6, photons=60_000,
                                  radius=0.25, **opts).film.image).mean((0, 1))
    r = render_result(scene, integrator="path", spp=512, **opts)
    pt = np.asarray(r.film.image).mean((0, 1))
    se = np.sqrt(np.asarray(r.film.variance).sum((0, 1))) / (24 * 18)
    assert sp == pytest.approx(pt, abs=float(0.05 * pt.max() + 4 * se.max()))
