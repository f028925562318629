"""Photons from emitting CSG parts, and the refusal of emitting planes (rtref.photon.trace).

The validation suite found that photon mapping and SPPM shot no photons from emitting CSG
leaves: an integrating shell built by CSG rendered ``Le (1 + rho)`` (direct light only)
instead of ``Le sum_j rho^j`` (-24%), while the path tracer was right.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rtref
from helpers import at, scene_of, surface
from rtref.device.scene import build
from rtref.lpe.classes import choose
from rtref.photon.emission import EmittingPlaneError
from rtref.photon.trace import trace_photons
from rtref.rendering.render import render_result
from rtref.scene.description import CSG, Camera, Cylinder, Plane, Sphere, Transform

RHO, LE, DEPTH = 0.5, 1.0, 6


def shell():
    """A sphere of radius 2 minus one of radius 1, the camera in the cavity. The cavity's
    wall is the right part's surface (normal flipped, facing the camera), diffuse ``rho``
    and emitting ``Le``: every point of it sees only the wall, so radiance is uniform,
    ``Le sum_{j < D} rho^j`` with ``D`` path segments at most."""
    outer = Sphere(radius=2.0, surface=surface(color=(0.3, 0.3, 0.3)))
    inner = Sphere(radius=1.0, surface=surface(color=(RHO,) * 3, emission=(LE,) * 3))
    cam = Camera(fov=90, transform=Transform(position=(0.2, 0.1, 0), rotate=(0, 0.1, 0)))
    return scene_of(outer, inner, CSG(op="difference", left_obj=outer, right_obj=inner),
                    camera=cam)


def _mean(integrator, max_depth=DEPTH, **kw):
    r = render_result(shell(), integrator=integrator, width=8, height=8,
                      max_depth=max_depth, seed=kw.pop("seed", 0), **kw)
    return float(np.asarray(r.film.image).mean())


EXPECT = LE * sum(RHO**j for j in range(DEPTH))  # 1.96875; the bug gave 1.5


@pytest.mark.parametrize("integrator, kw, bound", [
    # Measured over seeds 0-3 (width 8, 90 degrees, 50k photons, k 50) when the k-nearest
    # estimate still had its k / (k - 1) bias: +0.44% +- 0.23%; that estimate is now
    # exact for uniform density (rtref.photon.estimate), not re-measured.
    ("photon", dict(spp=2, photons=50_000, k=50, radius=0.3), 0.02),
    # 8 passes of 30k photons: -0.14% +- 0.03% (the shrinking radius's remaining bias).
    ("sppm", dict(spp=8, photons=30_000, radius=0.3), 0.02),
])
def test_csg_integrating_shell(integrator, kw, bound):
    """Both photon passes reach ``Le sum rho^j`` within a 2% bound (the measured biases
    above plus > 4 seed-to-seed standard deviations); the bug was -24%. The eye pass's
    direct part (max_depth 2: ``Le (1 + rho)``, no photon contributes) stays exact."""
    assert _mean(integrator, **kw) == pytest.approx(EXPECT, rel=bound)
    assert _mean(integrator, max_depth=2, **kw) == pytest.approx(LE * (1 + RHO), rel=1e-3)


def test_shell_bookkeeping_and_power():
    """With a CSG emitter the bookkeeping holds per channel (|z| < 4 against the
    roulette's noise, rtref.photon.trace.PhotonStats.z). The cavity's wall
    is all boundary, so every candidate is kept: the power is ``pi Le 4 pi r^2``."""
    photons, st = trace_photons(build(shell(), 8, 8), 20_000, seed=3)
    assert np.all(np.abs(st.z()) < 4.0)
    assert st.escaped == pytest.approx(0.0, abs=1e-9)  # a closed cavity
    assert st.emitted == pytest.approx(math.pi * LE * 4 * math.pi, rel=1e-5)
    assert st.shot == 20_000 and st.stored == len(photons) > 0


def test_partly_hidden_leaf_emits_from_its_boundary_only():
    """The union of two emitting unit spheres 1 apart, in a diffuse room (a sphere of
    radius 10): a cap of height 1/2, a quarter of each sphere, lies inside the other and
    emits nothing. Kept candidates carry ``pi Le A_leaf / N``, so the power is 0.75 of
    both spheres' up to the binomial error of the kept fraction (sd 0.22% at 40k
    candidates; the bound is 4 sd)."""
    a = Sphere(radius=1.0, transform=at(-0.5, 0, 0))
    b = Sphere(radius=1.0, transform=at(0.5, 0, 0))
    room = Sphere(radius=10.0, surface=surface(color=(0.5, 0.5, 0.5)))
    s = scene_of(a, b, room, CSG(op="union", left_obj=a, right_obj=b, surface=surface(
        color=(0.4, 0.4, 0.4), emission=(2.0, 1.0, 0.5))),
                 camera=Camera(transform=Transform(position=(-5, 0, 0))))
    n = 40_000
    photons, st = trace_photons(build(s, 8, 8), n, seed=5, max_depth=3)
    full = math.pi * np.array([2.0, 1.0, 0.5]) * 2 * 4 * math.pi
    sd = math.sqrt(0.75 * 0.25 / n)
    assert st.emitted / full == pytest.approx(np.full(3, 0.75), abs=4 * sd)
    assert st.shot == pytest.approx(0.75 * n, abs=4 * sd * n)
    assert np.all(np.abs(st.z()) < 4.0)
    # Photons leave outward: every one stored on the union arrived from outside it (the
    # side of its outward normal), none from a hidden cap inside.
    p = np.stack([np.asarray(photons.position[c]) for c in range(3)], 1)
    wi = np.stack([np.asarray(photons.wi[c]) for c in range(3)], 1)
    nrm = np.stack([np.asarray(photons.normal[c]) for c in range(3)], 1)
    on_union = np.linalg.norm(p, axis=1) < 5
    assert on_union.sum() > 100
    assert ((wi * nrm).sum(1)[on_union] > 0).all()


def test_csg_cylinder_all_boundary():
    """An emitting cylinder (side and caps) inside a big sphere it is intersected with: all
    of it is boundary, every candidate is kept, and the power is ``pi Le A``."""
    cyl = Cylinder(radius=0.5, height=1.0, transform=at(0, 0, 0, rotate=(0.1, 0.2, 0)),
                   surface=surface(color=(0.2, 0.2, 0.2), emission=(1.0, 1.0, 1.0)))
    big = Sphere(radius=10.0, surface=surface(color=(0.5, 0.5, 0.5)))
    s = scene_of(cyl, big, CSG(op="intersection", left_obj=cyl, right_obj=big),
                 camera=Camera(transform=Transform(position=(-5, 0, 0))))
    _, st = trace_photons(build(s, 8, 8), 20_000, seed=1)
    area = 2 * math.pi * 0.5 * (0.5 + 1.0)
    assert st.shot == 20_000
    assert st.emitted == pytest.approx(np.full(3, math.pi * area), rel=1e-5)


def _emitting_plane_scene(csg: bool):
    lamp = Plane(transform=at(0, 0, 2, rotate=(0.5, 0, 0)),
                 surface=surface(color=(0, 0, 0), emission=(1, 1, 1)))
    floor = Plane(surface=surface(color=(0.5, 0.5, 0.5)))
    if csg:
        ball = Sphere(radius=3.0, transform=at(0, 0, 2))
        return scene_of(floor, lamp, ball, CSG(op="intersection", left_obj=lamp,
                                               right_obj=ball))
    return scene_of(floor, lamp)


@pytest.mark.parametrize("csg", [False, True])
@pytest.mark.parametrize("integrator", ["photon", "sppm"])
def test_emitting_planes_are_refused(integrator, csg):
    """An emitting plane (free, or a CSG leaf) has infinite area and power: photon passes
    refuse it with a located scene error naming the way out; the path tracer renders."""
    s = _emitting_plane_scene(csg)
    with pytest.raises(EmittingPlaneError, match="infinite plane.*--integrator path"):
        render_result(s, integrator=integrator, width=4, height=4, spp=1, photons=1000)
    assert isinstance(EmittingPlaneError("x"), rtref.SceneError)
    img = np.asarray(render_result(s, integrator="path", width=4, height=4, spp=1).film.image)
    assert np.isfinite(img).all()


def test_auto_never_picks_photon_for_emitting_planes():
    """``auto`` picks photon mapping for point-light caustics without emitters; an
    emitting plane (any emitter) makes it choose the path tracer, with or without an
    expression (rtref.lpe.classes.choose), so auto never meets the refusal."""
    from rtref.lpe import compile_lpe

    mirror = Sphere(radius=0.5, transform=at(0, 0, 1), surface=surface(kr=1.0))
    floor = Plane(surface=surface(color=(0.5, 0.5, 0.5)))
    plain = build(scene_of(mirror, floor, lights=[(1.0, (0, 0, 3))]), 4, 4).effects
    lamp = Plane(transform=at(0, 0, 5, rotate=(0.5, 0, 0)),
                 surface=surface(color=(0, 0, 0), emission=(1, 1, 1)))
    lit = scene_of(mirror, floor, lamp, lights=[(1.0, (0, 0, 3))])
    fx = build(lit, 4, 4).effects
    assert choose(plain, None)[0] == "photon"
    assert choose(plain, compile_lpe("LSDE"))[0] == "photon"
    for lpe in (None, compile_lpe("LSDE"), compile_lpe("L.*E")):
        assert choose(fx, lpe)[0] == "path"
    assert render_result(lit, width=4, height=4, spp=1).integrator == "path"
