"""Emitters other than point lights: emitting surfaces and the environment.

A surface with ``<emission>`` emits that radiance from its front side (the side its
outward normal points to, as Mitsuba's ``area`` emitter). Free spheres and cylinders are
sampled by area for next-event estimation; planes (infinite) and CSG parts are reached
by BSDF sampling only. The background is a uniform environment, sampled uniformly over
the sphere of directions (as Mitsuba's ``constant`` emitter).

For multiple importance sampling the integrator needs, at any emitting hit, the density
with which next-event estimation would have produced it: ``pdf_area[material]`` holds
``1 / (strategies * area)`` for sampleable emitters (zero elsewhere); it becomes a solid
angle density by ``dist^2 / cos``.
"""

from __future__ import annotations

from dataclasses import dataclass

from rtref.backend import Array2f, Array3f, Color3f, Float, UInt32, dr
from rtref.geometry.shapes import sample_area

INV_FOUR_PI = 0.25 / dr.pi


@dataclass
class EmitterSample:
    p: Array3f  # point on the emitter (or far away along the direction, environment)
    n: Array3f  # its normal (toward the receiver for the environment)
    Le: Color3f  # radiance leaving it toward the receiver
    pdf: Float  # solid angle density at the receiver, choice of strategy included
    is_env: object  # Bool: an environment direction (shadow ray to infinity)


class Emitters:
    """Area emitters (group position, primitive index, material index) and the
    environment, chosen uniformly for next-event estimation."""

    def __init__(self, area_emitters: list[tuple[int, int, int]], environment: bool,
                 pdf_area: Float):
        self.area = area_emitters
        self.environment = environment
        self.pdf_area = pdf_area  # per material, see the module docstring

    @property
    def strategies(self) -> int:
        return len(self.area) + (1 if self.environment else 0)

    def sample(self, scene, ref: Array3f, u1: Float, u2: Array2f, active) -> EmitterSample:
        """Choose a strategy with ``u1``, then a point or direction with ``u2``."""
        n_s = self.strategies
        pick = dr.minimum(UInt32(u1 * n_s), n_s - 1)
        p, n, Le = Array3f(0.0), Array3f(0.0), Color3f(0.0)
        pdf = Float(0.0)
        is_env = pick == len(self.area) if self.environment else active & False
        for e, (k, i, mat) in enumerate(self.area):
            chosen = pick == e
            pe, ne = sample_area(scene.geometry.groups[k], i, u2)
            p, n = dr.select(chosen, pe, p), dr.select(chosen, ne, n)
            Le = dr.select(chosen, dr.gather(Color3f, scene.materials.rows.emission,
                                             UInt32(mat)), Le)
            pdf = dr.select(chosen, dr.gather(Float, self.pdf_area, UInt32(mat)), pdf)
        # Area density -> solid angle: dist^2 / cos at the emitter (front side only).
        v = p - ref
        dist2 = dr.squared_norm(v)
        cos_e = -dr.dot(n, v) * dr.rsqrt(dist2)
        pdf = dr.select(cos_e > 0, pdf * dist2 / cos_e, 0.0)
        if self.environment:
            d = _uniform_sphere_dir(u2)
            p = dr.select(is_env, d, p)  # a direction, for is_env lanes
            Le = dr.select(is_env, scene.background, Le)
            pdf = dr.select(is_env, INV_FOUR_PI / n_s, pdf)
        return EmitterSample(p, n, Le, pdf, is_env)

    def pdf_env(self) -> float:
        """Solid angle density of a direction under next-event estimation."""
        return INV_FOUR_PI / self.strategies if self.environment else 0.0


def _uniform_sphere_dir(u: Array2f) -> Array3f:
    z = dr.fma(-2.0, u.x, 1.0)
    r = dr.safe_sqrt(1.0 - z * z)
    s, c = dr.sincos(2.0 * dr.pi * u.y)
    return Array3f(r * c, r * s, z)
