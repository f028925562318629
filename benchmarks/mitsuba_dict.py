"""A minimal rtref-description -> Mitsuba 3 scene dictionary, for benchmarks and tests.

This is *not* rtref's Mitsuba converter (:mod:`rtref.convert`).
It translates a small subset exactly and refuses everything else with
:class:`ValueError`, so that a benchmark or test never compares against a silently
different scene. The subset:

- objects: free spheres and planes (no cylinders, no CSG);
- surfaces, each *pure* (one lobe of weight 1, no texture, no bump map):
  diffuse (``k_d = 1``, colour C), mirror (``reflection = 1``) or smooth dielectric
  (``refractionamount = 1``); no Phong, no mixtures;
- ``<emission>`` on spheres (an area light), with any of the surfaces above;
- point lights, and the background: its colour (a uniform environment, black allowed)
  and its refraction (the exterior index of every dielectric);
- the pinhole camera.

Conventions (``shared/spec/scene-format.md`` against Mitsuba 3.9's plugins):

- Camera. rtref's camera looks along its local +x, +z up, +y to the image's left.
  Mitsuba's ``perspective`` sensor looks along its local +z, +y up, +x to the image's
  left (``Transform4f.look_at`` builds the columns ``(left, up, dir)``). So the sensor's
  ``to_world`` is ``[R e_y, R e_z, R e_x | position]``. ``fov`` is horizontal in both
  (``fov_axis = "x"``). rtref has no pixel filter (a camera ray's radiance counts for the
  pixel it falls in), which is Mitsuba's ``box`` reconstruction filter. The sampler is
  ``independent`` (rtref's stratified jitter has the same expectation).
- Sphere: ``sphere`` with ``center`` and ``radius`` (a rotation does not matter: every
  translated surface and emission is uniform).
- Plane: rtref's plane is the infinite z = 0 of its local frame; Mitsuba's
  ``rectangle`` is [-1, 1]^2 at z = 0 with normal +z, here scaled by
  :data:`PLANE_HALF_SIZE`. Beyond that the two differ: a point lit from a distance
  of ~1e3 receives ~1e-6 of the irradiance a unit distance away, and the environment
  seen below the horizon through the gap is ~(h / 1e3)^2 of its irradiance at height h.
  A camera that sees the horizon does see the difference there (the far floor against
  the background), within a fraction of a pixel row of it.
- Diffuse: ``twosided`` ``diffuse`` with ``reflectance`` = C. rtref's opaque lobes are
  two-sided (a surface seen from behind is shaded with the normal turned to the viewer),
  Mitsuba's ``diffuse`` alone is black from behind.
- Mirror: ``twosided`` ``conductor`` with ``material = "none"`` (reflectance 1, white,
  as the spec's mirror), two-sided for the same reason.
- Dielectric: ``dielectric`` with ``int_ior`` = the surface's ``refraction`` and
  ``ext_ior`` = the background's (Mitsuba's default ``ext_ior`` is air, 1.000277, not 1).
  Both are one-sided in the same way: the side decides entering or leaving.
- Emission: an ``area`` emitter of ``radiance`` = the emission, on the sphere; both emit
  from the front (outward) side only.
- Background: a ``constant`` emitter of ``radiance`` = its colour (none if black).
- Point light: ``point`` with ``intensity`` = ``int * color`` (radiant intensity, W/sr per
  channel, in both).
- Integrator (:func:`path_integrator`): Mitsuba's ``path`` with the same ``max_depth``
  (the same meaning in both: 1 = emitters seen directly, 2 = direct light, ...) and
  Mitsuba's default ``rr_depth = 5``, which is rtref's ``RR_DEPTH``.
"""

from __future__ import annotations

import math

import numpy as np

from rtref.scene.description import Plane, Scene, Sphere
from rtref.scene.surface import Surface

PLANE_HALF_SIZE = 1e3  # scene units; the rectangle stands in for the infinite plane
RR_DEPTH = 5  # Mitsuba's default rr_depth, the same as rtref's path tracer


def _rgb(value) -> dict:
    return {"type": "rgb", "value": [float(v) for v in value]}


def _bsdf(surface: Surface | None, background_ior: float, where: str) -> dict:
    """The Mitsuba BSDF of ``surface``, which must be one pure lobe (module docstring)."""
    s = surface if surface is not None else Surface()
    if s.texture is not None or s.bumpmap is not None:
        raise ValueError(f"{where}: textures and bump maps are not translated by "
                         f"mitsuba_dict")
    if s.ks != 0.0:
        raise ValueError(f"{where}: surface has specularamount > 0; mitsuba_dict does not "
                         f"translate the Phong lobe")
    kr, kt = s.kr, s.kt
    if kr == 0.0 and kt == 0.0:
        return {"type": "twosided",
                "bsdf": {"type": "diffuse", "reflectance": _rgb(s.color)}}
    if kr == 1.0 and kt == 0.0:
        return {"type": "twosided", "bsdf": {"type": "conductor", "material": "none"}}
    if kr == 0.0 and kt == 1.0:
        return {"type": "dielectric", "int_ior": float(s.ior),
                "ext_ior": float(background_ior)}
    raise ValueError(f"{where}: surface mixes lobes (reflection {kr:g}, refractionamount "
                     f"{kt:g}); mitsuba_dict translates pure diffuse, mirror or "
                     f"dielectric surfaces only")


def camera_to_world(R: np.ndarray, position) -> np.ndarray:
    """The sensor's 4x4 ``to_world``: Mitsuba's local (left, up, forward) = (x, y, z) is
    rtref's local (+y, +z, +x), rotated by R and moved to ``position``."""
    m = np.eye(4)
    m[:3, 0] = R @ (0.0, 1.0, 0.0)  # left
    m[:3, 1] = R @ (0.0, 0.0, 1.0)  # up
    m[:3, 2] = R @ (1.0, 0.0, 0.0)  # forward
    m[:3, 3] = position
    return m


def path_integrator(max_depth: int) -> dict:
    """Mitsuba's ``path`` integrator with rtref's meaning of ``max_depth`` (the same)."""
    return {"type": "path", "max_depth": int(max_depth), "rr_depth": RR_DEPTH}


def to_mitsuba_dict(scene: Scene, width: int, height: int, spp: int,
                    integrator: dict | None = None) -> dict:
    """A ``mi.load_dict`` dictionary for ``scene`` (the subset of the module docstring).

    ``integrator`` (e.g. :func:`path_integrator`) goes under the key ``"integrator"``;
    without it the caller adds one. Raises :class:`ValueError` for any object, surface or
    setting outside the subset.
    """
    import mitsuba as mi

    T = mi.ScalarTransform4f
    bg = scene.background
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
    if integrator is not None:
        out["integrator"] = integrator
    if any(c < 0.0 or not math.isfinite(c) for c in bg.color):
        raise ValueError(f"{bg.location}: background colour must be finite and >= 0")
    if any(c > 0.0 for c in bg.color):
        out["environment"] = {"type": "constant", "radiance": _rgb(bg.color)}

    for i, obj in enumerate(scene.roots):
        where = f"{obj.location} ({type(obj).__name__.lower()} {obj.name or i})"
        if isinstance(obj, Sphere):
            shape = {"type": "sphere", "center": [float(v) for v in obj.transform.position],
                     "radius": float(obj.radius)}
        elif isinstance(obj, Plane):
            m = obj.transform.matrix() @ np.diag([PLANE_HALF_SIZE, PLANE_HALF_SIZE, 1.0, 1.0])
            shape = {"type": "rectangle", "to_world": T(m.tolist())}
        else:
            raise ValueError(f"{where}: mitsuba_dict translates spheres and planes only")
        shape["bsdf"] = _bsdf(obj.surface, bg.ior, where)
        emission = obj.surface.emission if obj.surface is not None else None
        if emission is not None and max(emission) > 0.0:
            if not isinstance(obj, Sphere):
                raise ValueError(f"{where}: mitsuba_dict translates emission on spheres "
                                 f"only")
            shape["emitter"] = {"type": "area", "radiance": _rgb(emission)}
        out[f"shape_{i}"] = shape

    for i, light in enumerate(scene.lights):
        I = [float(light.intensity * c) for c in light.color]
        if not all(math.isfinite(v) for v in I):
            raise ValueError(f"{light.location}: light intensity is not finite")
        out[f"light_{i}"] = {"type": "point",
                             "position": [float(v) for v in light.position],
                             "intensity": _rgb(I)}
    return out


__all__ = ["PLANE_HALF_SIZE", "RR_DEPTH", "camera_to_world", "path_integrator",
           "to_mitsuba_dict"]
