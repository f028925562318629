"""rtref's delta lights as Mitsuba 3 emitters, each exact:

===========  ======================================================================
rtref        Mitsuba
===========  ======================================================================
point        ``point``, ``position``, ``intensity = int * color``
spot         ``spot``, ``to_world`` with +z along the axis and the light's position,
             ``intensity``, ``cutoff_angle``, ``beam_width`` (degrees); a projected
             texture as its ``bitmap`` (the texels written as a float32 EXR, ``raw``,
             the same ``to_uv`` as a surface's) under the light's own rotation
directional  ``directional``, ``to_world`` with +z along the direction the light
             travels (a rotation), ``irradiance = int * color``
envmap       ``envmap``, the texels written as a float32 EXR beside the output (the
             texels Mitsuba decoded from the original file, so a PNG's sRGB is not
             decoded twice), the same ``scale`` and the rotation as ``to_world``
===========  ======================================================================
"""

from __future__ import annotations

import hashlib

import numpy as np

from rtref.convert.plugins import ImageData, Point, Transform4, rgb
from rtref.convert.textures import Images, bitmap
from rtref.device.lights import unit_direction
from rtref.materials.texture import as_rgb
from rtref.scene.description import EnvironmentMap, Light

__all__ = ["envmap_emitter", "light_emitter"]


def _frame(z: np.ndarray, position=(0.0, 0.0, 0.0)) -> Transform4:
    """A rigid ``to_world`` mapping +z to the unit vector ``z`` and the origin to
    ``position`` (the other two axes any orthonormal completion)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, np.cross(z, x), z, position
    return Transform4(m)


def light_emitter(light: Light) -> dict:
    """The Mitsuba emitter of ``light`` (the module's table)."""
    value = rgb([light.intensity * c for c in light.color])
    if light.kind == "spot":
        out = {"type": "spot", "intensity": value,
               "to_world": _frame(unit_direction(light), light.position),
               "cutoff_angle": float(light.cutoff_angle), "beam_width": float(light.beam)}
        if light.texture is not None:
            # The image turns with the spot's own x and y axes, so its frame is kept.
            m = np.eye(4)
            m[:3, :3], m[:3, 3] = np.asarray(light.rotation, np.float64), light.position
            out["to_world"] = Transform4(m)
            out["texture"] = _spot_bitmap(light)
        return out
    if light.kind == "directional":
        return {"type": "directional", "irradiance": value,
                "to_world": _frame(unit_direction(light))}
    return {"type": "point", "position": Point(tuple(float(v) for v in light.position)),
            "intensity": value}


def _spot_bitmap(light: Light) -> dict:
    px = np.ascontiguousarray(as_rgb(light.texture.pixels), np.float32)
    # Named by content: another spot's image of the same file name is another file.
    name = f"spot_{light.texture.file.stem}_{hashlib.sha1(px.tobytes()).hexdigest()[:8]}"
    out = bitmap(light.texture, Images(), None)
    out["data"] = ImageData(name, px)
    return out


def envmap_emitter(m: EnvironmentMap) -> dict:
    """The Mitsuba ``envmap`` of environment map ``m`` (the module's table)."""
    stem = m.file.stem if m.file is not None else "texels"
    frame = np.eye(4)
    frame[:3, :3] = np.asarray(m.rotation, np.float64)
    return {"type": "envmap",
            "bitmap": ImageData(f"envmap_{stem}", np.ascontiguousarray(m.pixels, np.float32)),
            "scale": float(m.scale), "to_world": Transform4(frame)}
