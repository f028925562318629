"""Spot and directional lights in closed form (rtref.device.lights, next-event estimation in
rtref.integrators.common.point_lights, photon emission in rtref.photon.trace).

A Lambert floor of albedo RHO under each light, against what the light's definition
gives in numpy (float64):

- directional, irradiance E arriving at angle theta: reflected radiance
  ``RHO / pi E cos(theta)`` everywhere it is unshadowed;
- spot, intensity I at height h: ``RHO / pi I s(theta') cos(theta) / r^2`` with Mitsuba's
  falloff ``s`` (spot.cpp: 1 inside the beam width, ``(c - theta') / (c - b)`` out to the
  cutoff c, 0 beyond), written here independently of rtref's;
- the photons that first land on a finite floor carry, in sum, the floor's integral of
  the same irradiance (the binomial noise of which photons land there is the tolerance).

What would make them fail: a wrong falloff (linear in cos instead of the angle, the
beam edge misplaced, the default beam width not 3/4 of the cutoff), the cosine
missing, the light's direction reversed, a wrong emission disc area or power.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import scene_of, surface
from rtref.core.backend import Array3f, Bool, Color3f, Float, dr
from rtref.device.lights import cone_solid_angle, spot_solid_angle
from rtref.device.scene import build
from rtref.integrators.common import point_lights, trace
from rtref.materials.bsdf import SurfaceBSDF
from rtref.photon.emission import light_powers
from rtref.photon.trace import DIRECT, trace_photons
from rtref.rendering.render import render_result
from rtref.scene.description import Camera, Light, Plane, Transform
from rtref.scene.errors import SceneError
from rtref.scene.meshes import mesh_from_arrays

RHO = 0.7


def mitsuba_falloff(cos_t: np.ndarray, cutoff_deg: float, beam_deg: float) -> np.ndarray:
    """Mitsuba 3's ``SpotLight::falloff_curve`` (src/emitters/spot.cpp) in float64."""
    c, b = math.radians(cutoff_deg), math.radians(beam_deg)
    with np.errstate(invalid="ignore", divide="ignore"):
        ramp = (c - np.arccos(np.clip(cos_t, -1, 1))) / (c - b)
    s = np.where(cos_t >= math.cos(b), 1.0, ramp)
    return np.where(cos_t > math.cos(c), s, 0.0)


def floor_direct(scene, q: np.ndarray) -> np.ndarray:
    """Direct light reflected straight up from floor points ``q`` ((n, 2), z = 0) through
    next-event estimation to every light: (n, 3)."""
    dev = build(scene, 4, 4)
    n = len(q)
    o = Array3f(Float(q[:, 0].astype(np.float32)), Float(q[:, 1].astype(np.float32)),
                dr.full(Float, 0.25, n))
    d = Array3f(0.0, 0.0, -1.0)
    hit, wi, m = trace(dev, o, d, Bool(True))
    m, ns = dev.shading.apply(hit, m, wi, hit.valid)
    L = point_lights(dev, SurfaceBSDF(dev.effects), hit, m, ns, wi, hit.valid, Color3f(0.0))
    return np.asarray(L).T


def floor(**kw) -> Plane:
    return Plane(surface=surface(color=(RHO,) * 3), **kw)


def grid(half: float, n: int) -> np.ndarray:
    x = np.linspace(-half, half, n)
    return np.stack(np.meshgrid(x, x), -1).reshape(-1, 2)


# ---- Directional: E cos(theta) ----

@pytest.mark.parametrize("theta_deg, phi_deg", [(0.0, 0.0), (35.0, 20.0), (70.0, 200.0)])
def test_directional_irradiance_is_E_cos(theta_deg, phi_deg):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    direction = (math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), -math.cos(t))
    E, color = 3.0, (1.0, 0.5, 0.25)
    scene = scene_of(floor())
    scene.lights = [Light(kind="directional", intensity=E, color=color,
                          direction=tuple(5 * v for v in direction))]  # not unit: normalised
    q = grid(50.0, 11)  # far from the origin too: no falloff with distance
    expect = RHO / math.pi * E * math.cos(t) * np.array(color)
    np.testing.assert_allclose(floor_direct(scene, q), np.broadcast_to(expect, (len(q), 3)),
                               rtol=2e-6)


def test_directional_light_from_below_and_shadows_are_dark():
    # Light travelling up never reaches the floor's top; an occluder above casts a sharp
    # shadow.
    scene = scene_of(floor())
    scene.lights = [Light(kind="directional", intensity=1.0, direction=(0.0, 0.0, 1.0))]
    assert np.all(floor_direct(scene, grid(1.0, 3)) == 0.0)
    roof = mesh_from_arrays(np.array([[-1, -1, 2], [1, -1, 2], [1, 1, 2], [-1, 1, 2.0]]),
                            np.array([[0, 1, 2], [0, 2, 3]]))
    scene = scene_of(floor(), roof)
    scene.lights = [Light(kind="directional", intensity=1.0, direction=(0.0, 0.0, -1.0))]
    L = floor_direct(scene, np.array([[0.0, 0.0], [0.9, -0.9], [1.1, 0.0], [3.0, 3.0]]))
    np.testing.assert_allclose(L[:, 0], [0, 0, RHO / math.pi, RHO / math.pi], rtol=2e-6)


def test_whitted_image_of_a_floor_under_a_directional_light_is_uniform():
    # Every pixel sees the floor: the whole image is RHO / pi E cos(theta).
    t = math.radians(40.0)
    cam = Camera(fov=50, transform=Transform(position=(0, 0, 3), rotate=(0, 0.25, 0)))
    scene = scene_of(floor(), camera=cam)
    scene.lights = [Light(kind="directional", intensity=2.0,
                          direction=(math.sin(t), 0.0, -math.cos(t)))]
    img = np.asarray(render_result(scene, integrator="whitted", width=12, height=8,
                                   aa="none").film.image)
    np.testing.assert_allclose(img, RHO / math.pi * 2.0 * math.cos(t), rtol=2e-6)


# ---- Spot: Mitsuba's falloff ----

SPOTS = [  # position, axis, cutoff, beam (None: Mitsuba's default, 3/4 of the cutoff)
    ((0.0, 0.0, 2.0), (0.0, 0.0, -1.0), 30.0, 20.0),
    ((0.5, -0.3, 1.5), (0.3, 0.2, -1.0), 40.0, None),
    ((0.0, 0.0, 3.0), (0.0, 0.0, -1.0), 25.0, 25.0),  # the beam fills the cone: a hard edge
    ((0.0, 0.0, 1.5), (0.1, 0.0, -1.0), 60.0, 0.0),  # falloff from the axis on
]


@pytest.mark.parametrize("pos, axis, cutoff, beam", SPOTS)
def test_spot_falloff_on_a_plane_is_mitsubas(pos, axis, cutoff, beam):
    I, color = 5.0, (1.0, 0.8, 0.3)
    scene = scene_of(floor())
    scene.lights = [Light(kind="spot", intensity=I, color=color, position=pos,
                          direction=axis, cutoff_angle=cutoff, beam_width=beam)]
    b = 0.75 * cutoff if beam is None else beam
    q = grid(3.0, 61)
    v = np.c_[q, np.zeros(len(q))] - np.asarray(pos)
    r = np.linalg.norm(v, axis=1)
    cos_axis = v @ (np.asarray(axis) / np.linalg.norm(axis)) / r
    # float32 decides the points within 1e-4 rad of an edge either way: not compared
    edges = [math.radians(cutoff), math.radians(b)]
    ang = np.arccos(np.clip(cos_axis, -1, 1))
    keep = np.all([np.abs(ang - e) > 1e-4 for e in edges], axis=0)
    cos_floor = pos[2] / r
    expect = (RHO / math.pi * I * mitsuba_falloff(cos_axis, cutoff, b) * cos_floor
              / r**2)[:, None] * np.array(color)
    got = floor_direct(scene, q)
    assert keep.sum() > 0.9 * len(q) and (expect[keep, 0] > 0).sum() > 100
    np.testing.assert_allclose(got[keep], expect[keep], rtol=1e-4, atol=1e-7)


def test_spot_solid_angle_integrates_the_falloff():
    # Power = I times the falloff's integral over the sphere, checked by quadrature on
    # the smooth pieces (inside the beam, the ramp; beyond the cutoff it is 0).
    for cutoff, beam in [(30.0, 20.0), (40.0, 30.0), (25.0, 25.0), (60.0, 0.0),
                         (170.0, 100.0)]:
        quad = 0.0
        for lo, hi in [(0.0, beam), (beam, cutoff)]:
            th = math.radians(lo) + (np.arange(200_000) + 0.5) / 200_000 * math.radians(hi - lo)
            f = mitsuba_falloff(np.cos(th), cutoff, beam) * np.sin(th)
            quad += 2 * math.pi * f.mean() * math.radians(hi - lo)  # midpoints
        assert spot_solid_angle(cutoff, beam) == pytest.approx(quad, rel=1e-6), cutoff
    assert cone_solid_angle(90.0) == pytest.approx(2 * math.pi)


# ---- Photon emission ----

HALF = 2.0  # the finite floor's half-size


def square_floor():
    v = np.array([[-HALF, -HALF, 0], [HALF, -HALF, 0], [HALF, HALF, 0], [-HALF, HALF, 0.0]])
    return mesh_from_arrays(v, np.array([[0, 1, 2], [0, 2, 3]]), smooth=False,
                            surface=surface(color=(RHO,) * 3))


def direct_power_on_floor(scene, n: int, seed: int) -> tuple[np.ndarray, float]:
    """The summed power of the photons that first land on the floor, and the standard
    error of that sum (the photons' powers as independent draws)."""
    photons, _ = trace_photons(build(scene, 4, 4), n, seed=seed, max_depth=1)
    kind = np.asarray(photons.kind)
    power = np.asarray(photons.power)[:, kind == DIRECT]
    # Every shot photon is a draw of "power if it lands here, else 0".
    se = math.sqrt(n * np.var(np.r_[power[0], np.zeros(n - power.shape[1])]))
    return power.sum(1), se


def test_directional_photons_deliver_E_cos_times_the_floors_area():
    t = math.radians(30.0)
    E = 2.0
    cam = Camera(transform=Transform(position=(0, 0, 1)))
    scene = scene_of(square_floor(), camera=cam)
    scene.lights = [Light(kind="directional", intensity=E,
                          direction=(math.sin(t), 0.0, -math.cos(t)))]
    dev = build(scene, 4, 4)
    R = dev.bounds[1]
    (_, _, phi), = light_powers(dev)
    np.testing.assert_allclose(phi, E * math.pi * R * R, rtol=1e-12)
    got, se = direct_power_on_floor(scene, 200_000, seed=3)
    expect = E * math.cos(t) * (2 * HALF) ** 2
    assert abs(got[0] - expect) < 4 * se, (got, expect, se)
    assert se < 0.01 * expect


@pytest.mark.parametrize("cutoff, beam", [(30.0, 20.0), (50.0, None)])
def test_spot_photons_deliver_the_falloffs_irradiance(cutoff, beam):
    pos, I = np.array([0.3, 0.0, 1.5]), 4.0
    axis = np.array([0.4, 0.1, -1.0])
    scene = scene_of(square_floor())
    scene.lights = [Light(kind="spot", intensity=I, position=tuple(pos), direction=tuple(axis),
                          cutoff_angle=cutoff, beam_width=beam)]
    b = 0.75 * cutoff if beam is None else beam
    (_, _, phi), = light_powers(build(scene, 4, 4))
    np.testing.assert_allclose(phi, I * spot_solid_angle(cutoff, b), rtol=1e-12)
    # The floor's irradiance integrated on a fine grid (midpoints; the falloff's edges
    # add a quadrature error far below the photons' noise).
    m = 1200
    x = (np.arange(m) + 0.5) / m * 2 * HALF - HALF
    q = np.stack(np.meshgrid(x, x), -1).reshape(-1, 2)
    v = np.c_[q, np.zeros(len(q))] - pos
    r = np.linalg.norm(v, axis=1)
    irr = I * mitsuba_falloff(v @ (axis / np.linalg.norm(axis)) / r, cutoff, b) * pos[2] / r**3
    expect = irr.sum() * (2 * HALF / m) ** 2
    got, se = direct_power_on_floor(scene, 200_000, seed=5)
    assert abs(got[0] - expect) < 4 * se, (got, expect, se)
    assert se < 0.01 * expect


# ---- Bad descriptions ----

@pytest.mark.parametrize("light, what", [
    (Light(kind="area"), "expected one of point, spot, directional"),
    (Light(kind="spot", cutoff_angle=200.0), "0 < cutoff_angle <= 180"),
    (Light(kind="spot", cutoff_angle=20.0, beam_width=30.0), "beam_width <= cutoff_angle"),
    (Light(kind="directional", direction=(0.0, 0.0, 0.0)), "not all 0"),
    (Light(kind="spot", direction=(float("nan"), 0.0, 1.0)), "three finite numbers"),
])
def test_meaningless_lights_are_refused(light, what):
    scene = scene_of(floor())
    scene.lights = [light]
    with pytest.raises(SceneError, match=what):
        build(scene, 4, 4)
