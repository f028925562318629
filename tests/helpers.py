"""Small builders for tests: scene descriptions in Python, renders as numpy arrays,
Dr.Jit arrays to and from numpy."""

from __future__ import annotations

import numpy as np

from rtref.core.backend import Array2f, Array3f, Float
from rtref.scene.description import Background, Camera, Light, Plane, Scene, Transform
from rtref.scene.surface import Surface


def scene_of(*objects, lights=(), background=(0, 0, 0), bg_ior=1.0, camera=None) -> Scene:
    s = Scene()
    s.objects = list(objects)
    s.lights = [Light(intensity=i, position=p) for i, p in lights]
    s.background = Background(color=background, ior=bg_ior)
    s.camera = camera or Camera()
    return s


def at(x, y, z, rotate=(0, 0, 0)) -> Transform:
    return Transform(position=(x, y, z), rotate=rotate)


def surface(**kw) -> Surface:
    return Surface(**kw)


def render_np(scene: Scene, **options) -> np.ndarray:
    from rtref.rendering.render import render_result

    return np.asarray(render_result(scene, **options).film.image)


def glass_ball_furnace():
    """A white diffuse sphere (radius 0.5) inside a ball of GGX glass (radius 1, alpha
    1e-3, no diffuse lobe) in a white environment, seen from x = -5: a furnace, L = 1."""
    import rtref
    from rtref.scene.mitsuba_materials import RoughDielectric

    scene = rtref.loads(
        '<scene><camera fov="30"><position x="-5" y="0" z="0"/></camera>'
        '<background><color r="1" g="1" b="1"/></background>'
        '<sphere radius="1"><surface><color r="1" g="1" b="1"/></surface></sphere>'
        '<sphere radius="0.5"><surface><color r="1" g="1" b="1"/></surface></sphere>'
        '</scene>')
    glass = scene.objects[0].surface
    glass.kq, glass.rough_dielectric = 1.0, RoughDielectric(1e-3, "ggx", 1.5)
    return scene


def np2(a) -> np.ndarray:
    """A Dr.Jit array (N-vector of lanes) as numpy (lanes, N)."""
    return np.asarray(a).T if np.asarray(a).ndim == 2 else np.asarray(a)


def v3(a: np.ndarray) -> Array3f:
    """numpy (lanes, 3) as an Array3f; :func:`v2` likewise for (lanes, 2)."""
    return Array3f(*(Float(np.ascontiguousarray(c, dtype=np.float32)) for c in a.T))


def v2(a: np.ndarray) -> Array2f:
    return Array2f(*(Float(np.ascontiguousarray(c, dtype=np.float32)) for c in a.T))


# A Lambert floor (z = 0) under a strong point light FLOOR_H above the origin: a nearly
# uniform irradiance E = I h / (h^2 + x^2)^(3/2), the photon estimates' reference.
FLOOR_H, FLOOR_I, FLOOR_RHO = 10.0, 100.0, 0.5


def lit_floor():
    """The floor's device scene and its material as the kernels see it."""
    from rtref.core.backend import Color3f
    from rtref.device.scene import build
    from rtref.materials.surface import Material

    s = scene_of(Plane(surface=surface(color=(FLOOR_RHO,) * 3)),
                 lights=[(FLOOR_I, (0, 0, FLOOR_H))])
    m = Material(Color3f(FLOOR_RHO), Float(1.0), Float(0.0), Float(0.0), Float(0.0),
                 Float(0.0), Float(1.0), Color3f(0.0), Float(0.0), Float(1.0))
    return build(s, 4, 4), m


def floor_points(q: np.ndarray) -> Array3f:
    """Points ``(x, y)`` (an (n, 2) float32 array) on the floor."""
    return Array3f(Float(q[:, 0]), Float(q[:, 1]), Float(np.zeros(len(q), np.float32)))


def floor_radiance(q: np.ndarray) -> np.ndarray:
    """The floor's reflected radiance ``rho / pi E`` at points ``(x, y)``."""
    return FLOOR_RHO / np.pi * FLOOR_I * FLOOR_H / (FLOOR_H**2 + (q**2).sum(1)) ** 1.5


# A comparison small and quick enough for tests (rtref validate SCENE...): a diffuse
# sphere on a plane under a point light, 16 x 12, and two integrators at two budgets and
# two seeds against a 256-spp Mitsuba reference.
STUDY_SCENE = """<scene>
  <camera fov="45"><position x="0" y="0" z="0"/></camera>
  <light int="40"><position x="2" y="3" z="3"/></light>
  <sphere radius="1.5"><surface specularamount="0"><color r="1" g="0.5" b="0"/></surface>
    <position x="6" y="0" z="0"/></sphere>
  <plane><surface specularamount="0"><color r="0.5" g="0.5" b="0.5"/></surface>
    <position x="0" y="0" z="-1.5"/></plane>
  <render width="16" height="12" max_depth="3"/>
</scene>
"""
STUDY_ARGS = ["--integrators", "path,mitsuba:path", "--spp", "2,8", "--seeds", "2",
              "--reference", "mitsuba:path@256"]


MITSUBA_REPLICAS = 16  # Mitsuba renders (seeds) behind a file's reference estimate


def mitsuba_file_estimate(path, spp: int, replicas: int = MITSUBA_REPLICAS):
    """Mitsuba's render of a scene file as written: ``replicas`` seeds of ``spp`` samples,
    as an Estimate (mean, variance of the mean, n = replicas)."""
    import mitsuba as mi

    from rtref.validation.stats import Estimate

    ms = mi.load_file(str(path))
    imgs = np.stack([np.asarray(mi.render(ms, spp=spp, seed=s), np.float64)
                     for s in range(replicas)])
    return Estimate(imgs.mean(0), imgs.var(0, ddof=1) / replicas, replicas)


def assert_primal_is_plain(scene, **options) -> None:
    """With a gradient on (the first ``surface.color`` parameter), the path replay
    renders exactly the plain image of ``scene``: applying the parameters keeps every
    lobe's weight (k_d would otherwise be recomputed from the weights it knows, adding a
    diffuse lobe)."""
    import rtref
    from rtref.core.backend import dr

    kw = {"integrator": "path", "spp": 3, "max_depth": 4, "width": 20, "height": 12,
          **options}
    plain = np.asarray(rtref.render(scene, **kw))
    params = rtref.traverse(scene)
    key = next(k for k in params.keys() if k.endswith("surface.color"))
    dr.enable_grad(params[key])
    try:
        np.testing.assert_array_equal(np.asarray(rtref.render(scene, **kw)), plain)
    finally:
        dr.disable_grad(params[key])
