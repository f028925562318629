"""The Monte Carlo path tracer (the report's 6.4, made to follow diffuse rays).

At every vertex: emitted light seen along the ray (weighted by MIS against next-event
estimation), next-event estimation to every point light and to one emitter strategy
(an emitting sphere or cylinder, or the environment), then one continuation sampled
from the surface mixture (a lobe by its weight, then a direction). MIS uses the power
heuristic; Russian roulette starts at ``RR_DEPTH`` bounces (:mod:`rtref.integrators.common`)
and is unbiased. ``max_depth`` counts segments exactly as Mitsuba's ``path`` does (1:
emitters seen directly, 2: direct light, ...). One Dr.Jit loop traces all paths of a pass.

The body reads as Mitsuba's ``path.cpp``: intersect, emission, next-event estimation,
sample, advance (the estimates live in :mod:`rtref.integrators.common`). What a light path
expression or a subset changes is asked of them at the same points (:class:`Subset` and
the hooks of :class:`rtref.lpe.filter.PathFilter`).

``subset="whitted"`` renders exactly what the Whitted integrator estimates: point lights
reached from a smooth vertex, and delta chains (mirror, dielectric) ending in emitters or
the background; a smooth vertex ends its path. Its expectation is Whitted's image (up to
Whitted's importance cutoff), which makes the two integrators comparable.

``paths`` (a :class:`rtref.lpe.filter.PathFilter`): only light paths its expression
accepts contribute; each path carries the reversed DFA's state ``q`` (``E`` first). An
emitter hit or the environment appends ``L``, next-event estimation appends the smooth
vertex's type and ``L`` (MIS weights unchanged: both strategies see the same class), a
sampled lobe appends its type. A dead state ends the path; terms no state accepts are
not traced (their random numbers are still drawn, so the other terms are unchanged);
where the language is finite the loop is unrolled and its last segment traces emission
only. With an expression every camera path leaves the lane's generator a fixed stride
past where it began (:func:`rtref.lpe.filter.end_sample`), so the next sample of a pass
draws the same numbers however long this path was: pruned and unpruned renders are
identical. (Without one the streams stay as they were: a plain render's image is the
same as before expressions existed; so classes sum exactly to the plain render where a
pass traces one sample per lane, spp <= 8, and to ``paths="L.*E"`` always.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtref.core.backend import PCG32, Array2f, Array3f, Bool, Color3f, Float, UInt32, dr
from rtref.device.scene import DeviceScene
from rtref.geometry.ray import Ray
from rtref.integrators.base import Integrator
from rtref.integrators.common import (
    BsdfStrategy,
    advance,
    emitted,
    emitter_nee,
    point_lights,
    trace,
)
from rtref.integrators.prb import replay
from rtref.lpe.filter import PathFilter
from rtref.materials.bsdf import SurfaceBSDF

__all__ = ["SUBSETS", "Path", "PathState", "Subset", "radiance"]


@dataclass(frozen=True)
class Subset:
    """The part of light transport the path tracer estimates. The loop consults it at
    the points where it consults a light path expression."""

    emitter_nee: bool = True  # emitters by next-event estimation, emission MIS-weighted
    smooth_continues: bool = True  # a smooth vertex goes on (else: delta chains only)

    def sees(self, s: PathState) -> Bool:
        """Before emission: where light seen along the ray counts."""
        return s.active if self.smooth_continues else s.active & s.prev_delta

    def continues(self, bs, cont: Bool) -> Bool:
        """After a lobe was sampled: where the path goes on."""
        return cont if self.smooth_continues else cont & bs.delta


SUBSETS = {None: Subset(), "whitted": Subset(emitter_nee=False, smooth_continues=False)}


@dataclass
class PathState:
    ray_o: Array3f = field(default_factory=Array3f)
    ray_d: Array3f = field(default_factory=Array3f)
    beta: Color3f = field(default_factory=Color3f)  # path throughput
    L: Color3f = field(default_factory=Color3f)  # radiance gathered
    eta: Float = field(default_factory=Float)  # product of relative IORs crossed
    depth: UInt32 = field(default_factory=UInt32)  # bounces so far
    prev_pdf: Float = field(default_factory=Float)  # BSDF density of the last bounce
    prev_delta: Bool = field(default_factory=Bool)  # ... or it was a delta (or the camera)
    prev_p: Array3f = field(default_factory=Array3f)  # where the last bounce happened
    q: UInt32 = field(default_factory=UInt32)  # DFA state of the reversed expression
    active: Bool = field(default_factory=Bool)


def radiance(scene: DeviceScene, ray: Ray, rng: PCG32, max_depth: int, active: Bool,
             subset: str | None = None, paths: PathFilter | None = None) -> Color3f:
    """Radiance along the camera rays ``ray``, one path per lane (module docstring)."""
    fx, em, sh = scene.effects, scene.emitters, scene.shading
    pf = paths or PathFilter(None)
    sub = SUBSETS[subset]
    bsdf = SurfaceBSDF(fx)
    pf.prune_lobes(bsdf)
    max_depth = pf.max_depth(max_depth)
    # Terms traced (a term no accepted path contains is not; an emitter sample's random
    # numbers are drawn all the same).
    emission, nee = pf.needs("L"), pf.needs("DL", "GL")
    nee_points = fx.point_lights > 0 and bsdf.smooth and nee
    nee_area = em.strategies > 0 and bsdf.smooth and sub.emitter_nee

    def body(s: PathState, rng: PCG32, last: bool = False):
        hit, wi, m = trace(scene, s.ray_o, s.ray_d, s.active)  # wi: toward the last vertex
        # ---- Emitted light along the ray, MIS-weighted against next-event estimation ----
        if emission:
            seen = sub.sees(s) & pf.sees_light(s.q)
            bsdf_strategy = BsdfStrategy(s.prev_pdf, s.prev_p, s.prev_delta)
            s.L = emitted(scene, hit, m, wi, s.beta, seen, s.L,
                          bsdf_strategy if sub.emitter_nee else None)
        m, ns = sh.apply(hit, m, wi, hit.valid)
        go_on = s.active & hit.valid & (s.depth + 1 < max_depth)
        if last:  # the deepest segment of an unrolled loop: emission only
            s.active = Bool(False)
            return s, rng
        # ---- Next-event estimation: point lights, then one emitter strategy ----
        lobes = pf.nee_lobes(s.q)
        if nee_points:
            s.L = point_lights(scene, bsdf, hit, m, ns, wi, go_on, s.L, s.beta, lobes)
        if nee_area:
            s.L = emitter_nee(scene, bsdf, hit, m, ns, wi, rng, go_on, s.L, s.beta, lobes,
                              pruned=not nee)
        # ---- Continue the path: sample the surface mixture ----
        bs = bsdf.sample(m, ns, wi, rng.next_float32(),
                         Array2f(rng.next_float32(), rng.next_float32()), go_on)
        if sh.need_dp:
            bs.valid &= sh.visible(hit, ns, bs.wo)
        cont = sub.continues(bs, go_on & bs.valid)
        s.q, cont, weight = pf.sampled(s.q, bsdf, m, ns, wi, bs, cont, rng)
        # ---- Update the loop state, then Russian roulette ----
        advance(s, hit, bs, weight, cont, rng)
        return s, rng

    s = PathState(ray.o, ray.d, Color3f(1.0), Color3f(0.0), Float(1.0), UInt32(0),
                  Float(0.0), Bool(True), ray.o, pf.eye_start(), Bool(active))
    start = pf.begin_sample(rng)
    if pf.unrolled():
        # A finite language: at most max_depth segments, so the loop is unrolled and
        # its last segment compiles no next-event estimation and no sampling.
        for d in range(max_depth):
            s, rng = body(s, rng, last=d == max_depth - 1)
    else:
        s, rng = dr.while_loop((s, rng), lambda s, rng: s.active, body,
                               labels=("state", "rng"), label="rtref.path")
    pf.end_sample(rng, start)
    return s.L


class Path(Integrator):
    """The path tracer (the module docstring); differentiable by path replay
    (:mod:`rtref.integrators.prb`)."""

    name = "path"
    differentiable = True
    misses = ("a path tracer cannot sample a point light (a delta) through a specular "
              "chain: paths L S... from point lights are never found")
    auto_reason = "the path tracer computes every such path, unbiased"

    @staticmethod
    def estimates(types) -> list[str]:
        parts = [f"L{types.any()}E"] if types.soft else []
        if types.point_lights and types.smooth:
            parts.append(f"L[{types.smooth}]{types.any()}E")
        return parts

    def sample(self, scene, ray, sampler, active):
        o = self.options
        return radiance(scene, ray, sampler, o.max_depth, active, o.subset, self.paths)

    def sample_adjoint(self, scene, ray, sampler, active, dL):
        return replay(scene, ray, sampler, self.options.max_depth, active, dL, radiance)
