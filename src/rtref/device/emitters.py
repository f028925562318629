"""Emitters other than point lights: emitting surfaces and the environment.

A surface with ``<emission>`` emits that radiance from its front side (the side its
outward normal points to, as Mitsuba's ``area`` emitter). Free spheres and cylinders are
sampled by area for next-event estimation; planes (infinite) and CSG parts are reached
by BSDF sampling only (the photon tracer emits from emitting CSG spheres and cylinders
too, :mod:`rtref.photon.emission`, and refuses emitting planes). The background is a
uniform environment, sampled uniformly over the sphere of directions (as Mitsuba's
``constant`` emitter), or an environment map, sampled by its luminance
(:mod:`rtref.device.environment`, Mitsuba's ``envmap``).

For multiple importance sampling the integrator needs, at any emitting hit, the density
with which next-event estimation would have produced it: ``pdf_area[material]`` holds
``1 / (strategies * area)`` for sampleable emitters (zero elsewhere); it becomes a solid
angle density by ``dist^2 / cos``.
"""

from __future__ import annotations

from dataclasses import dataclass

from rtref.core.backend import Array2f, Array3f, Color3f, Float, UInt32, dr
from rtref.geometry.sampling import from_frame, sample_area, uniform_sphere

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
                 pdf_area: Float, areas: list[float] | None = None,
                 radiances: list[tuple] | None = None, sphere_centre=None,
                 sphere_radius=None, has_spheres: bool = False, csg_area=None,
                 planes=None):
        self.area = area_emitters
        self.environment = environment
        self.pdf_area = pdf_area  # per material, see the module docstring
        # Host-side values for the photon mapper's power budget: area [units^2] and
        # emitted radiance of each area emitter.
        self.areas = areas or []
        self.radiances = radiances or []
        # Per material: centre and radius of an emitting sphere (radius 0 elsewhere), for
        # the density of cone sampling in pdf_hit.
        self.sphere_centre = sphere_centre
        self.sphere_radius = sphere_radius
        self.has_spheres = has_spheres
        # Photon emission only (never next-event estimation, pdf_area is zero there):
        # emitting CSG spheres and cylinders as (group position, primitive index, material
        # index, leaf area, radiance), and the emitting planes (free or CSG; description
        # objects, for the photon tracer's refusal), whose area is infinite.
        self.csg_area = csg_area or []
        self.planes = planes or []
        # The environment map (rtref.device.environment) where the environment is one.
        self.envmap = None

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
            g = scene.geometry.groups[k]
            pe, ne = sample_area(g, i, u2)
            # Area density -> solid angle: dist^2 / cos at the emitter (front side only).
            v = pe - ref
            dist2 = dr.squared_norm(v)
            cos_e = -dr.dot(ne, v) * dr.rsqrt(dist2)
            pa = dr.gather(Float, self.pdf_area, UInt32(mat))
            pe_pdf = dr.select(cos_e > 0, pa * dist2 / cos_e, 0.0)
            if g.kind == "sphere":
                # Outside the sphere, sample the cone it subtends (Mitsuba's sphere does
                # too): no sample is wasted on its far side.
                c, r = g.value("position", i), g.value("radius", i)
                pc, nc, cone_pdf, outside = sample_sphere_cone(ref, c, r, u2)
                pe = dr.select(outside, pc, pe)
                ne = dr.select(outside, nc, ne)
                pe_pdf = dr.select(outside, cone_pdf / self.strategies, pe_pdf)
            p, n = dr.select(chosen, pe, p), dr.select(chosen, ne, n)
            Le = dr.select(chosen, dr.gather(Color3f, scene.materials.rows.emission,
                                             UInt32(mat)), Le)
            pdf = dr.select(chosen, pe_pdf, pdf)
        if self.environment and self.envmap is not None:
            d, _, pdf_d, Le_d = self.envmap.sample(u2, is_env)
            p = dr.select(is_env, d, p)
            Le = dr.select(is_env, Le_d, Le)
            pdf = dr.select(is_env, pdf_d / n_s, pdf)
        elif self.environment:
            d = uniform_sphere(u2)
            p = dr.select(is_env, d, p)  # a direction, for is_env lanes
            Le = dr.select(is_env, scene.background, Le)
            pdf = dr.select(is_env, INV_FOUR_PI / n_s, pdf)
        return EmitterSample(p, n, Le, pdf, is_env)

    def shadow_ray(self, es: EmitterSample, p: Array3f, n: Array3f):
        """The shadow ray from surface point ``p`` (normal ``n``) to a sample: to its
        point, stopping just short, or along its direction to infinity (environment)."""
        from rtref.geometry.ray import INF, Ray, spawn_ray, spawn_ray_to

        shadow, _ = spawn_ray_to(p, n, es.p)
        if not self.environment:
            return shadow
        env = spawn_ray(p, n, es.p)  # es.p holds the direction
        return Ray(dr.select(es.is_env, env.o, shadow.o), dr.select(es.is_env, es.p, shadow.d),
                   dr.select(es.is_env, INF, shadow.tmax))

    def pdf_hit(self, scene, hit, ref: Array3f, active) -> Float:
        """Solid angle density at ``ref`` with which :meth:`sample` yields the emitting
        point ``hit`` (for MIS when a BSDF-sampled ray lands on an emitter)."""
        wi = ref - hit.p
        dist2 = dr.squared_norm(wi)
        cos_e = dr.dot(hit.n, wi) * dr.rsqrt(dist2)
        pa = dr.gather(Float, self.pdf_area, hit.material, active)
        pdf = pa * dist2 / dr.maximum(cos_e, 1e-20)
        is_sphere = dr.gather(Float, self.sphere_radius, hit.material, active) > 0
        if self.has_spheres:
            c = dr.gather(Array3f, self.sphere_centre, hit.material, active)
            r = dr.gather(Float, self.sphere_radius, hit.material, active)
            d2 = dr.squared_norm(ref - c)
            outside = is_sphere & (d2 > r * r * (1.0 + 1e-4))
            cone = dr.rcp(2.0 * dr.pi * cone_one_minus_cos(r * r / d2)) / self.strategies
            pdf = dr.select(outside, cone, pdf)
        return dr.select(active, pdf, 0.0)

    def pdf_env(self) -> float:
        """Solid angle density of a direction under next-event estimation."""
        return INV_FOUR_PI / self.strategies if self.environment else 0.0

    def pdf_env_map(self, d: Array3f, active) -> Float:
        """Solid angle density of world direction ``d`` toward an environment map under
        next-event estimation (its share of the strategies included)."""
        return self.envmap.pdf(d, active) / self.strategies


def sample_sphere_cone(ref: Array3f, c: Array3f, r: Float, u: Array2f):
    """A point on the part of sphere (c, r) visible from ``ref``, sampled uniformly in the
    cone of directions it subtends: ``cos theta = 1 - u (1 - cos theta_max)``, density
    ``1 / (2 pi (1 - cos theta_max))`` per solid angle. Returns the point, its normal,
    the density and whether ``ref`` lies outside (elsewhere the result is unused)."""
    v = c - ref
    d2 = dr.squared_norm(v)
    d = dr.sqrt(d2)
    outside = d2 > r * r * (1.0 + 1e-4)
    sin2_max = r * r / d2
    one_minus_cos = cone_one_minus_cos(sin2_max)
    cos_t = dr.fma(-u.x, one_minus_cos, 1.0)
    sin2_t = dr.maximum(1.0 - cos_t * cos_t, 0.0)
    s, co = dr.sincos(2.0 * dr.pi * u.y)
    w = from_frame(v / d, Array3f(dr.sqrt(sin2_t) * co, dr.sqrt(sin2_t) * s, cos_t))
    # Nearest intersection of ref + t w with the sphere.
    t = d * cos_t - dr.safe_sqrt(r * r - d2 * sin2_t)
    p = dr.fma(w, t, ref)
    n = dr.normalize(p - c)
    pdf = dr.rcp(2.0 * dr.pi * one_minus_cos)
    return p, n, pdf, outside


def cone_one_minus_cos(sin2: Float) -> Float:
    """``1 - cos theta_max = sin^2 / (1 + sqrt(1 - sin^2))`` without cancellation, so
    that a small or distant sphere keeps a finite cone density."""
    return sin2 / (1.0 + dr.safe_sqrt(1.0 - sin2))


