"""Small builders for tests: scene descriptions in Python, renders as numpy arrays."""

from __future__ import annotations

import numpy as np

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
