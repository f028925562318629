"""A minimal rtref-description -> Mitsuba 3 scene dictionary, for the benchmark and tests.

This is *not* rtref's Mitsuba converter (that is a later issue, under ``converters/``).
It covers exactly what ``scenes/bench-diffuse.xml`` needs and nothing else: spheres and
planes with purely diffuse, untextured surfaces, point lights, a black background and the
pinhole camera. Anything outside that subset raises :class:`ValueError`, so that a
benchmark or test never compares against a silently different scene.

Conventions (``shared/spec/scene-format.md`` against Mitsuba 3.9's plugins):

- Camera. rtref's camera looks along its local +x, +z up, +y to the image's left.
  Mitsuba's ``perspective`` sensor looks along its local +z, +y up, +x to the image's
  left (``Transform4f.look_at`` builds the columns ``(left, up, dir)``). So the sensor's
  ``to_world`` is ``[R e_y, R e_z, R e_x | position]``. ``fov`` is horizontal in both
  (``fov_axis = "x"``). rtref has no pixel filter (a camera ray's radiance counts for the
  pixel it falls in), which is Mitsuba's ``box`` reconstruction filter.
- Sphere: ``sphere`` with ``center`` and ``radius`` (a rotation does not matter).
- Plane: rtref's plane is the infinite z = 0 of its local frame; Mitsuba's
  ``rectangle`` is [-1, 1]^2 at z = 0 with normal +z, here scaled by
  :data:`PLANE_HALF_SIZE`. Beyond that the two differ, but a point lit from a distance
  of ~1e3 receives ~1e-6 of the irradiance a unit distance away.
- Surface: ``twosided`` ``diffuse`` with ``reflectance`` = C. rtref's opaque lobes are
  two-sided (a surface seen from behind is shaded with the normal turned to the viewer),
  Mitsuba's ``diffuse`` alone is black from behind.
- Point light: ``point`` with ``intensity`` = ``int * color`` (radiant intensity, W/sr per
  channel, in both).
"""

from __future__ import annotations

import math

import numpy as np

from rtref.scene.description import Plane, Scene, Sphere, Surface

PLANE_HALF_SIZE = 1e3  # scene units; the rectangle stands in for the infinite plane


def _check_diffuse(surface: Surface | None, where: str) -> tuple[float, float, float]:
    """The diffuse colour C of ``surface``, which must be purely diffuse."""
    s = surface if surface is not None else Surface()
    lobes = {"reflection": s.reflection, "refractionamount": s.refraction_amount,
             "specularamount": s.specular_amount}
    used = [name for name, weight in lobes.items() if weight != 0.0]
    if used:
        raise ValueError(f"{where}: surface has {', '.join(used)} > 0; mitsuba_dict "
                         f"translates purely diffuse surfaces only")
    if s.texture is not None or s.bumpmap is not None or s.emission is not None:
        raise ValueError(f"{where}: textures, bump maps and emission are not translated "
                         f"by mitsuba_dict")
    return tuple(float(c) for c in s.color)


def _bsdf(color: tuple[float, float, float]) -> dict:
    return {"type": "twosided",
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": color}}}


def camera_to_world(R: np.ndarray, position) -> np.ndarray:
    """The sensor's 4x4 ``to_world``: Mitsuba's local (left, up, forward) = (x, y, z) is
    rtref's local (+y, +z, +x), rotated by R and moved to ``position``."""
    m = np.eye(4)
    m[:3, 0] = R @ (0.0, 1.0, 0.0)  # left
    m[:3, 1] = R @ (0.0, 0.0, 1.0)  # up
    m[:3, 2] = R @ (1.0, 0.0, 0.0)  # forward
    m[:3, 3] = position
    return m


def to_mitsuba_dict(scene: Scene, width: int, height: int, spp: int) -> dict:
    """A ``mi.load_dict`` dictionary for ``scene`` (the subset of the module docstring).

    The integrator is left out: the caller adds one under the key ``"integrator"``.
    Raises :class:`ValueError` for any object, surface or setting outside the subset.
    """
    import mitsuba as mi

    T = mi.ScalarTransform4f
    if any(c != 0.0 for c in scene.background.color):
        raise ValueError("mitsuba_dict translates a black background only")
    if scene.background.ior != 1.0:
        raise ValueError("mitsuba_dict translates a background refraction of 1 only")

    cam = scene.camera
    out: dict = {
        "type": "scene",
        "sensor": {
            "type": "perspective",
            "fov": float(cam.fov),
            "fov_axis": "x",
            "to_world": T(camera_to_world(cam.transform.rotation_matrix(),
                                          cam.transform.position).tolist()),
            "film": {"type": "hdrfilm", "width": width, "height": height,
                     "pixel_format": "rgb", "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": spp},
        },
    }

    for i, obj in enumerate(scene.roots):
        where = f"{obj.location} ({type(obj).__name__.lower()} {obj.name or i})"
        color = _check_diffuse(obj.surface, where)
        if isinstance(obj, Sphere):
            shape = {"type": "sphere", "center": [float(v) for v in obj.transform.position],
                     "radius": float(obj.radius)}
        elif isinstance(obj, Plane):
            m = obj.transform.matrix() @ np.diag([PLANE_HALF_SIZE, PLANE_HALF_SIZE, 1.0, 1.0])
            shape = {"type": "rectangle", "to_world": T(m.tolist())}
        else:
            raise ValueError(f"{where}: mitsuba_dict translates spheres and planes only")
        shape["bsdf"] = _bsdf(color)
        out[f"shape_{i}"] = shape

    for i, light in enumerate(scene.lights):
        I = [float(light.intensity * c) for c in light.color]
        if not all(math.isfinite(v) for v in I):
            raise ValueError(f"{light.location}: light intensity is not finite")
        out[f"light_{i}"] = {"type": "point",
                             "position": [float(v) for v in light.position],
                             "intensity": {"type": "rgb", "value": I}}
    return out


__all__ = ["PLANE_HALF_SIZE", "camera_to_world", "to_mitsuba_dict"]
