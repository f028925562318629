"""Small builders for tests: scene descriptions in Python, renders as numpy arrays,
Dr.Jit arrays to and from numpy."""

from __future__ import annotations

import numpy as np

from rtref.backend import Array2f, Array3f, Float
from rtref.scene.description import (
    Background,
    Camera,
    Light,
    Scene,
    Surface,
    Transform,
)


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
    from rtref.rendering import render_result

    return np.asarray(render_result(scene, **options).film.image)


def np2(a) -> np.ndarray:
    """A Dr.Jit array (N-vector of lanes) as numpy (lanes, N)."""
    return np.asarray(a).T if np.asarray(a).ndim == 2 else np.asarray(a)


def v3(a: np.ndarray) -> Array3f:
    """numpy (lanes, 3) as an Array3f; :func:`v2` likewise for (lanes, 2)."""
    return Array3f(*(Float(np.ascontiguousarray(c, dtype=np.float32)) for c in a.T))


def v2(a: np.ndarray) -> Array2f:
    return Array2f(*(Float(np.ascontiguousarray(c, dtype=np.float32)) for c in a.T))
