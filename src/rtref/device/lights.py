"""Delta lights on the device: point, spot and directional (Mitsuba 3's ``point``,
``spot`` and ``directional`` emitters).

- point: radiant intensity ``I`` [W/sr] per channel; a surface at distance r whose
  normal is tilted by theta from the light receives ``E = I cos(theta) / r^2`` (scene
  format, "Frame and units");
- spot: the same times the falloff ``s(theta')`` of the angle ``theta'`` between the
  beam's axis and the direction toward the surface (:func:`spot_falloff`, Mitsuba's
  ``spot.cpp``);
- textured spot (Mitsuba's spot ``texture``): the spot's value times the image's colour
  where the direction falls in the beam's projection (:func:`spot_emission`);
- directional: irradiance ``E`` [W/m^2] per channel from an infinitely distant source,
  arriving along ``axis``: ``E cos(theta)`` on a surface, no falloff with distance.

The kind of each light is the scene's structure (each kind traces its own code); every
value (positions, axes, angles, intensities) is an opaque device array, so scenes that
differ in values share kernels, and a scene of point lights compiles what it always did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from rtref.core.backend import (
    NUMPY_FLOAT,
    Array2f,
    Array3f,
    Color3f,
    Float,
    UInt32,
    dr,
    from_numpy,
)
from rtref.materials.texture import ImageTexture, as_rgb
from rtref.scene.description import LIGHT_KINDS, Light
from rtref.scene.errors import SceneError


class Cone(NamedTuple):
    """A spot's beam as its falloff reads it: ``cos(cutoff)``, ``cos(beam_width)``, the
    cutoff in radians and ``1 / (cutoff - beam_width)`` [1/rad]."""

    cos_cutoff: Float
    cos_beam: Float
    cutoff: Float
    inv_width: Float


class LightRow(NamedTuple):
    """One light, broadcast: its kind, position (unused by a directional light), ``I``
    or ``E`` per channel, unit axis (spot: the beam's; directional: where the light
    travels; point: None) and the spot's :class:`Cone` (else None)."""

    kind: str
    position: Array3f
    intensity: Color3f
    axis: Array3f | None = None
    cone: Cone | None = None
    texture: SpotTexture | None = None


class SpotTexture(NamedTuple):
    """A spot's projected image: the image, the world axes ``x`` and ``y`` of the spot's
    frame and ``1 / tan(cutoff)``, each opaque (a value of the scene, not of its
    kernels)."""

    image: ImageTexture
    x: Array3f
    y: Array3f
    inv_uv_factor: Float


def spot_uv(tex: SpotTexture, x: Float, y: Float, z: Float) -> Array2f:
    """Mitsuba's spot ``direction_to_uv`` of the direction ``(x, y, z)`` in the spot's frame
    (any length): ``1/2 + 1/2 (x, y) / (z tan(cutoff))``, so that the cone of the cutoff
    is the disc inscribed in the unit square."""
    k = 0.5 * tex.inv_uv_factor / z
    return Array2f(dr.fma(x, k, 0.5), dr.fma(y, k, 0.5))


def spot_emission(light: LightRow, to_light: Array3f) -> Float | Color3f:
    """What a spot's intensity is multiplied by toward a surface, ``to_light`` the unit
    direction from the surface to the light: the falloff :func:`spot_falloff` of the
    angle off the axis, times the projected image's colour at :func:`spot_uv` for a
    textured spot (Mitsuba's spot ``eval_direction``: the texture is read only where
    the falloff is positive)."""
    s = spot_falloff(-dr.dot(light.axis, to_light), light.cone)
    if light.texture is None:
        return s
    tex = light.texture
    uv = spot_uv(tex, -dr.dot(tex.x, to_light), -dr.dot(tex.y, to_light),
                 -dr.dot(light.axis, to_light))
    return s * tex.image.lookup(uv, s > 0)


def spot_falloff(cos_theta: Float, cone: Cone) -> Float:
    """Mitsuba's spot falloff at ``cos_theta``, the cosine of the angle between the beam's
    axis and the emitted direction: 1 where ``cos_theta >= cos(beam_width)``, else
    ``(cutoff - acos(cos_theta)) / (cutoff - beam_width)`` (linear in the angle), and 0
    unless ``cos_theta > cos(cutoff)``."""
    beam = dr.select(cos_theta >= cone.cos_beam, 1.0,
                     (cone.cutoff - dr.acos(cos_theta)) * cone.inv_width)
    return dr.select(cos_theta > cone.cos_cutoff, beam, 0.0)


def uniform_cone(u: Array2f, cos_cutoff: Float) -> Array3f:
    """A direction uniform in the cone about +z within the angle whose cosine is
    ``cos_cutoff`` (density ``1 / (2 pi (1 - cos_cutoff))``): ``cos theta`` uniform."""
    cos_t = dr.fma(-u.x, 1.0 - cos_cutoff, 1.0)
    sin_t = dr.safe_sqrt(1.0 - cos_t * cos_t)
    s, c = dr.sincos(2.0 * dr.pi * u.y)
    return Array3f(sin_t * c, sin_t * s, cos_t)


def cone_solid_angle(cutoff_deg: float) -> float:
    """Solid angle [sr] of the cone within ``cutoff_deg`` of an axis, ``2 pi (1 - cos c)``."""
    return 2.0 * math.pi * (1.0 - math.cos(math.radians(cutoff_deg)))


def spot_solid_angle(cutoff_deg: float, beam_deg: float) -> float:
    """The falloff integrated over the sphere [sr], so that a spot's power is ``I`` times
    it: ``2 pi int_0^c s(theta) sin(theta) dtheta = 2 pi (1 - (sin c - sin b) / (c - b))``
    (integrating ``(c - theta) sin(theta)`` by parts), ``2 pi (1 - cos c)`` where the beam
    fills the cone."""
    c, b = math.radians(cutoff_deg), math.radians(beam_deg)
    if c - b < 1e-6 * max(c, 1e-30):
        return cone_solid_angle(cutoff_deg)
    return 2.0 * math.pi * (1.0 - (math.sin(c) - math.sin(b)) / (c - b))


def unit_direction(light: Light) -> np.ndarray:
    """``light.direction`` normalised (float64)."""
    d = np.asarray(light.direction, np.float64)
    return d / np.linalg.norm(d)


def check_light(light: Light) -> None:
    """Refuse a light whose kind or fields have no meaning, with its location."""
    what = f"light {light.name!r}" if light.name else "light"
    loc = light.location if light.location.line else None
    if light.kind not in LIGHT_KINDS:
        raise SceneError(f"{what}: kind {light.kind!r}, expected one of "
                         f"{', '.join(LIGHT_KINDS)}", loc)
    if light.texture is not None and light.kind != "spot":
        raise SceneError(f"{what}: a {light.kind} light with a texture; only a spot "
                         "light projects one", loc)
    if light.kind == "point":
        return
    d = np.asarray(light.direction, np.float64)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or not np.linalg.norm(d) > 0:
        raise SceneError(f"{what}: {light.kind} light direction {light.direction}, "
                         "expected three finite numbers, not all 0", loc)
    if light.kind == "spot":
        c, b = light.cutoff_angle, light.beam
        if not (0.0 < c <= 180.0 and 0.0 <= b <= c):
            raise SceneError(f"{what}: spot light cutoff_angle {c} and beam_width {b} "
                             "degrees, expected 0 < cutoff_angle <= 180 and "
                             "0 <= beam_width <= cutoff_angle", loc)
        if light.texture is not None:
            _check_frame(light, what, loc)


def _check_frame(light: Light, what: str, loc) -> None:
    """A textured spot needs its frame: a proper rotation whose z column is the axis, and
    a cutoff below 90 degrees (the projection divides by the cosine)."""
    R = np.asarray(light.rotation if light.rotation is not None else np.nan, np.float64)
    ok = R.shape == (3, 3) and bool(np.all(np.isfinite(R)))
    ok = ok and np.allclose(R.T @ R, np.eye(3), atol=1e-5) and np.linalg.det(R) > 0
    if not (ok and np.allclose(R[:, 2], unit_direction(light), atol=1e-5)):
        raise SceneError(f"{what}: a textured spot light's rotation {light.rotation}, "
                         "expected a 3x3 proper rotation whose third column is the unit "
                         f"direction {tuple(unit_direction(light))}", loc)
    if not light.cutoff_angle < 90.0:
        raise SceneError(f"{what}: a textured spot light with cutoff_angle "
                         f"{light.cutoff_angle} degrees, expected below 90 (the image is "
                         "projected on a plane across the beam)", loc)


def _floats(values) -> Float:
    # Opaque, as the device scene's arrays are: a size-1 array would otherwise be a
    # literal baked into the kernel.
    x = from_numpy(Float, np.asarray(values, dtype=NUMPY_FLOAT))
    dr.make_opaque(x)
    return x


def _array3(tp, rows):
    a = np.asarray(rows, dtype=NUMPY_FLOAT).reshape(-1, 3)
    return tp(*(_floats(a[:, c]) for c in range(3)))


@dataclass
class PointLights:
    """Every delta light of a scene (the name is historical: point lights came first).

    ``position`` and ``intensity`` (``I * color`` or, for a directional light, ``E *
    color``) hold one row per light; ``kinds`` one of ``LIGHT_KINDS`` per light (empty:
    all point lights); ``axis`` and ``cone`` (the :class:`Cone` fields as arrays) exist
    only where a spot or directional light does, so a scene of point lights builds and
    evaluates nothing more than it did; ``angles`` are each spot's angles in degrees.
    ``textures``: each light's :class:`SpotTexture` or None (empty: none has one), and
    ``texture_means`` the mean RGB of each one's texels (host; None without).
    """

    position: Array3f
    intensity: Color3f  # I * color (E * color), per channel
    count: int
    kinds: tuple[str, ...] = ()
    axis: Array3f | None = None
    cone: Cone | None = None
    # host copies per light: a spot's (cutoff_angle, beam_width) in degrees, else None
    angles: tuple = ()
    textures: tuple = ()
    texture_means: tuple = ()
    _rows: list = field(default_factory=list)

    def __post_init__(self):
        # One broadcast scalar per light, for the unrolled loop over lights (gathered,
        # so gradients reach the arrays; evaluated once).
        self._rows = [(dr.gather(Array3f, self.position, UInt32(i)),
                       dr.gather(Color3f, self.intensity, UInt32(i)))
                      for i in range(self.count)]
        self._extra = {}
        for i in range(self.count):
            kind = self.kind(i)
            if kind == "point":
                continue
            axis = dr.gather(Array3f, self.axis, UInt32(i))
            cone = None if kind != "spot" else Cone(
                *(dr.gather(Float, c, UInt32(i)) for c in self.cone))
            texture = self.textures[i] if self.textures else None
            self._extra[i] = (axis, cone, texture)
        dr.eval(self._rows, [e[:2] for e in self._extra.values()])

    def kind(self, i: int) -> str:
        return self.kinds[i] if self.kinds else "point"

    def at(self, i: int) -> tuple[Array3f, Color3f]:
        return self._rows[i]

    def row(self, i: int) -> LightRow:
        """Light ``i`` with everything its kind needs."""
        return LightRow(self.kind(i), *self._rows[i], *self._extra.get(i, (None, None, None)))

    def with_intensity(self, intensity: Color3f) -> PointLights:
        """The same lights with ``intensity`` (one row per light) in place of theirs."""
        return replace(self, intensity=intensity, _rows=[])

    @staticmethod
    def build(lights: list[Light]) -> PointLights:
        """The device lights of ``lights`` (each checked by :func:`check_light`)."""
        for light in lights:
            check_light(light)
        position = _array3(Array3f, [light.position for light in lights] or [(0, 0, 0)])
        intensity = _array3(Color3f, [tuple(light.intensity * c for c in light.color)
                                      for light in lights] or [(0, 0, 0)])
        kinds = tuple(light.kind for light in lights)
        if all(k == "point" for k in kinds):
            return PointLights(position, intensity, len(lights))
        axis = _array3(Array3f, [unit_direction(light) if light.kind != "point"
                                 else (0.0, 0.0, 1.0) for light in lights])
        c = np.radians([light.cutoff_angle if light.kind == "spot" else 90.0
                        for light in lights])
        b = np.radians([light.beam if light.kind == "spot" else 45.0 for light in lights])
        with np.errstate(divide="ignore"):
            inv_width = 1.0 / (c - b)  # inf where the beam fills the cone: never read
        cone = Cone(_floats(np.cos(c)), _floats(np.cos(b)), _floats(c), _floats(inv_width))
        angles = tuple((light.cutoff_angle, light.beam) if light.kind == "spot" else None
                       for light in lights)
        textures, means = (), ()
        if any(light.texture is not None for light in lights):
            textures = tuple(_spot_texture(light) for light in lights)
            means = tuple(None if light.texture is None else
                          _mean_rgb(light.texture.pixels) for light in lights)
        return PointLights(position, intensity, len(lights), kinds, axis, cone, angles,
                           textures, means)


def _spot_texture(light: Light) -> SpotTexture | None:
    if light.texture is None:
        return None
    R = np.asarray(light.rotation, np.float64)
    try:
        image = ImageTexture.from_map(light.texture)
    except ValueError as e:
        what = f"light {light.name!r}" if light.name else "light"
        raise SceneError(f"{what}: projected image {light.texture.file}: {e}",
                         light.location if light.location.line else None) from None
    return SpotTexture(image, _array3(Array3f, R[:, 0]),
                       _array3(Array3f, R[:, 1]),
                       _floats([1.0 / math.tan(math.radians(light.cutoff_angle))]))


def _mean_rgb(pixels: np.ndarray) -> np.ndarray:
    return as_rgb(pixels).astype(np.float64).mean(axis=(0, 1))
