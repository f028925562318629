"""Mitsuba 3 path tracing with point lights replaced by small emitting spheres.

A path tracer never hits a point light with a sampled ray, so Mitsuba's ``path`` misses
every path that leaves a point light through a specular surface (``L S+ ...``: caustics).
An emitting sphere of radius ``a`` and radiance ``Le`` in place of a point light of
intensity ``I`` is hit by sampled rays, and it radiates the same intensity in every
direction when

    I = pi a^2 Le      (the sphere's projected area times its radiance),

so outside its penumbrae and the blur of its caustics it irradiates every surface as the
point light does (a uniformly radiant sphere is, seen from outside, a point source of
intensity ``pi a^2 Le``); the remaining differences vanish as ``a -> 0`` (to second order
for a symmetric blur, so a limit in ``a^2``).

One class of paths has no such limit: the sphere seen by the camera directly or through
specular surfaces only (``L S* E``). Its image shrinks with ``a`` while its radiance
grows as ``1 / a^2``, so a pixel keeps a finite share of the light's power (a highlight
on a mirror sphere); a point light has none of these paths in Mitsuba or in rtref (a
pinhole camera's rays never hit a point). :class:`SpherePath` is therefore Mitsuba's
path tracer (next-event estimation and BSDF sampling combined by the power heuristic,
rtref's ``mis_power``; Russian roulette as Mitsuba's ``path`` and ``prb``:
``src/python/python/ad/integrators/prb.py``) that counts emission from the substituted
spheres only on paths with at least one non-delta vertex. Every other emitter (area
lights, the environment) counts as in ``path``.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi

from rtref.integrators.common import mis_power

__all__ = ["SpherePath", "substitute_point_lights"]


class SpherePath(mi.SamplingIntegrator):
    """Mitsuba's ``path`` estimator that hides :attr:`hidden` emitters on paths made of
    delta vertices only (module docstring).

    Parameters (``mi.Properties``): ``max_depth`` (longest path in segments, Mitsuba's
    convention: 2 = direct light only), ``rr_depth`` (Russian roulette from this depth).
    Set :attr:`hidden` to the emitters (``mi.Emitter``) of the substituted spheres before
    rendering.
    """

    def __init__(self, props: mi.Properties) -> None:
        super().__init__(props)
        self.max_depth = int(props.get("max_depth", 8))
        self.rr_depth = int(props.get("rr_depth", 5))
        self.hidden: list = []

    def aov_names(self):
        return []

    @dr.syntax
    def sample(self, scene, sampler, ray, medium=None, active=True):
        bsdf_ctx = mi.BSDFContext()
        hidden = [mi.EmitterPtr(e) for e in self.hidden]

        ray = mi.Ray3f(ray)                            # current ray
        depth = mi.UInt32(0)                           # vertices so far
        L = mi.Spectrum(0)                             # radiance
        beta = mi.Spectrum(1)                          # path throughput
        eta = mi.Float(1)                              # relative IOR (Russian roulette)
        active = mi.Bool(active)
        smooth_seen = mi.Bool(False)                   # a non-delta vertex on the path
        prev_si = dr.zeros(mi.SurfaceInteraction3f)    # previous vertex
        prev_pdf = mi.Float(1)                         # its BSDF sample's pdf
        prev_delta = mi.Bool(True)                     # ... sampled from a delta lobe

        while dr.hint(active, max_iterations=max(self.max_depth, 1),
                      label="SpherePath"):
            si = scene.ray_intersect(ray, ray_flags=mi.RayFlags.All,
                                     coherent=(depth == 0), active=active)

            # ---- Emission where the ray lands (BSDF sampling's half of MIS) ----
            ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
            em_pdf = scene.pdf_emitter_direction(prev_si, ds, ~prev_delta)
            w_bsdf = dr.select(prev_delta, 1.0, mis_power(prev_pdf, em_pdf))
            is_hidden = mi.Bool(False)
            for e in hidden:  # unrolled over the scene's point lights, a handful
                is_hidden |= ds.emitter == e
            counts = active & (~is_hidden | smooth_seen)
            L += dr.select(counts, beta * w_bsdf * ds.emitter.eval(si, counts), 0)

            active_next = active & si.is_valid() & (depth + 1 < self.max_depth)
            bsdf = si.bsdf(ray)

            # ---- Next-event estimation ----
            active_em = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
            ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(), True,
                                                           active_em)
            active_em &= ds.pdf != 0.0
            wo = si.to_local(ds.d)
            bsdf_val, bsdf_pdf = bsdf.eval_pdf(bsdf_ctx, si, wo, active_em)
            w_em = dr.select(ds.delta, 1.0, mis_power(ds.pdf, bsdf_pdf))
            L += dr.select(active_em, beta * w_em * bsdf_val * em_weight, 0)

            # ---- BSDF sampling ----
            bs, bsdf_weight = bsdf.sample(bsdf_ctx, si, sampler.next_1d(),
                                          sampler.next_2d(), active_next)

            # ---- Update loop variables ----
            ray = si.spawn_ray(si.to_world(bs.wo))
            eta *= bs.eta
            beta *= bsdf_weight
            prev_si = si
            prev_pdf = bs.pdf
            prev_delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
            smooth_seen |= active_next & ~prev_delta
            beta_max = dr.max(mi.unpolarized_spectrum(beta))
            active_next &= beta_max != 0
            rr_prob = dr.minimum(beta_max * dr.square(eta), 0.95)
            rr_active = depth >= self.rr_depth
            beta[rr_active] *= dr.rcp(rr_prob)
            active_next &= ~rr_active | (sampler.next_1d() < rr_prob)
            depth[si.is_valid()] += 1
            active = active_next
        return L, mi.Bool(True), []


def substitute_point_lights(tree: dict, radius) -> tuple[dict, list[str]]:
    """A converted scene's dict (:meth:`rtref.convert.Converted.to_dict`) with each
    ``point`` emitter replaced by a black sphere of radius ``radius`` (one value, or one
    per light in the dict's order) carrying an ``area`` emitter of radiance

        Le = I / (pi a^2)   per channel,

    the same intensity ``I`` in every direction (module docstring). Returns the new dict
    and the keys of the spheres (to find their emitters in the loaded scene)."""
    out, keys, i = {}, [], 0
    for k, v in tree.items():
        if not (isinstance(v, dict) and v.get("type") == "point"):
            out[k] = v
            continue
        a = float(radius[i] if isinstance(radius, (list, tuple)) else radius)
        i += 1
        I = [float(x) for x in v["intensity"]["value"]]
        Le = [x / (math.pi * a * a) for x in I]
        key = f"{k}_sphere"
        out[key] = {"type": "sphere", "center": [float(x) for x in v["position"]],
                    "radius": a,
                    # Black: a light absorbs what falls on it (a point light is never hit).
                    "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb",
                                                                "value": [0.0, 0.0, 0.0]}},
                    "emitter": {"type": "area", "radiance": {"type": "rgb", "value": Le}}}
        keys.append(key)
    return out, keys


def sphere_emitters(ms, keys: list[str]) -> list:
    """The loaded scene's emitters of the shapes named ``keys``."""
    ids = set(keys)
    return [s.emitter() for s in ms.shapes() if s.id() in ids]
