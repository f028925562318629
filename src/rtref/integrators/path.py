"""The Monte Carlo path tracer (the report's 6.4, made to follow diffuse rays).

At every vertex: emitted light seen along the ray (weighted by MIS against next-event
estimation), next-event estimation to every point light and to one emitter strategy
(an emitting sphere or cylinder, or the environment), then one continuation sampled
from the surface mixture (a lobe by its weight, then a direction). MIS uses the power
heuristic; Russian roulette starts at ``RR_DEPTH`` bounces and is unbiased. ``max_depth``
counts segments exactly as Mitsuba's ``path`` does (1: emitters seen directly, 2: direct
light, ...). One Dr.Jit loop traces all paths of a pass.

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

from rtref.core.backend import PCG32, Array2f, Array3f, Bool, Color3f, Float, UInt32, UInt64, dr
from rtref.device.scene import DeviceScene
from rtref.geometry.ray import INF, Ray, spawn_ray, spawn_ray_to
from rtref.integrators.base import Integrator
from rtref.lpe.filter import PathFilter, end_sample, hash_uniform
from rtref.materials.bsdf import SurfaceBSDF

RR_DEPTH = 5  # as Mitsuba's path integrator's rr_depth


def roulette(beta: Color3f, eta: Float, depth: UInt32, u: Float) -> tuple[Color3f, Bool]:
    """Russian roulette from ``RR_DEPTH`` bounces on (Mitsuba's ``path``): a path goes on
    with probability ``q = min(max(beta) eta^2, 0.95)`` (``eta^2`` undoes the radiance
    scaling of refraction) and survivors are divided by ``q``, so it is unbiased. Returns
    the new throughput and whether the path survives."""
    q = dr.minimum(dr.max(beta) * eta * eta, 0.95)
    rr = depth >= RR_DEPTH
    survive = ~rr | (u < q)
    return dr.select(rr & survive, beta / q, beta), survive


def advance(s, hit, bs, weight: Color3f, cont: Bool, rng: PCG32) -> None:
    """Move path state ``s`` (a :class:`PathState` or the replay's) past vertex ``hit``
    along the sample ``bs`` of throughput ``weight`` where ``cont``, then Russian
    roulette: the loop-state update the path tracer and its replay share."""
    s.beta = dr.select(cont, s.beta * weight, s.beta)
    s.eta = dr.select(cont, s.eta * bs.eta, s.eta)
    nxt = spawn_ray(hit.p, hit.n, bs.wo)
    s.ray_o, s.ray_d = nxt.o, nxt.d
    s.prev_pdf, s.prev_delta, s.prev_p = bs.pdf, bs.delta, hit.p
    s.depth += 1
    s.beta, survive = roulette(s.beta, s.eta, s.depth, rng.next_float32())
    s.active = cont & survive & (dr.max(s.beta) > 0)


def mis_power(a: Float, b: Float) -> Float:
    """Power heuristic weight of strategy ``a`` against ``b`` (Veach 1997),
    ``a^2 / (a^2 + b^2)`` computed as ``1 / (1 + (b / a)^2)``: the densities of a small
    or distant emitter exceed float32's square root of its range (a cone density of
    1e20 from a point on an infinite plane far from a sphere light), where ``a^2 /
    (a^2 + b^2)`` is ``inf / inf``, a NaN that poisons the pixel. Both infinite: 1/2."""
    r = b / a
    w = dr.rcp(1.0 + r * r)
    return dr.select(a > 0, dr.select(dr.isnan(w), 0.5, w), 0.0)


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
    fx = scene.effects
    pf = paths or PathFilter(None)
    bsdf = SurfaceBSDF(fx)
    bsdf.sample_delta = pf.uses("S")
    bsdf.sample_smooth = pf.uses("D") or pf.uses("G")
    max_depth = pf.max_depth(max_depth)
    emission = pf.needs("L")
    em = scene.emitters
    sh = scene.shading
    whitted_only = subset == "whitted"
    nee_area = em.strategies > 0 and bsdf.smooth and not whitted_only
    nee_points = fx.point_lights > 0 and bsdf.smooth
    need_nee = pf.needs("DL", "GL")

    def body(s: PathState, rng: PCG32, last: bool = False):
        hit = scene.geometry.intersect(Ray(s.ray_o, s.ray_d, Float(INF)), s.active,
                                       sh.need_uv, sh.need_dp)
        wi = -s.ray_d  # toward the previous vertex
        seen = s.active if not whitted_only else s.active & s.prev_delta
        seen = seen & pf.eye_accepts(s.q, "L")  # (not &=: seen may be s.active)
        # ---- Emitted light along the ray ----
        if fx.background and emission:
            escaped = seen & ~hit.valid
            w = Float(1.0)
            if em.environment and not whitted_only:
                w = dr.select(s.prev_delta, 1.0, mis_power(s.prev_pdf, Float(em.pdf_env())))
            s.L += dr.select(escaped, s.beta * scene.background * w, 0.0)
        m = scene.materials.at(hit.material, hit.valid, fx)
        if fx.emitters and emission:
            front = seen & hit.valid & (dr.dot(hit.n, wi) > 0)
            w = Float(1.0)
            if em.area and not whitted_only:
                # The density with which next-event estimation would have found this
                # point, as a solid angle density at the previous vertex.
                p_light = em.pdf_hit(scene, hit, s.prev_p, front)
                w = dr.select(s.prev_delta, 1.0, mis_power(s.prev_pdf, p_light))
            s.L += dr.select(front, s.beta * m.emission * w, 0.0)
        m, ns = sh.apply(hit, m, wi, hit.valid)
        go_on = s.active & hit.valid & (s.depth + 1 < max_depth)
        if last:  # the deepest segment of an unrolled loop: emission only
            s.active = Bool(False)
            return s, rng
        # ---- Next-event estimation: point lights (deltas, no MIS) ----
        lobes = pf.smooth_lobes(s.q, "L")
        if nee_points and need_nee:
            for i in range(scene.lights.count):
                pos, intensity = scene.lights.at(i)
                shadow, dist = spawn_ray_to(hit.p, hit.n, pos)
                f = bsdf.eval(m, ns, wi, shadow.d, go_on, lobes) * dr.rcp(dist * dist)
                lit = go_on & (dr.max(f) > 0) & sh.visible(hit, ns, shadow.d)
                lit &= ~scene.geometry.occluded(shadow, lit)
                s.L += dr.select(lit, s.beta * f * intensity, 0.0)
        # ---- Next-event estimation: one emitter strategy, MIS against the BSDF ----
        if nee_area and not need_nee:
            for _ in range(3):  # pruned: keep the random stream of what follows
                rng.next_float32()
        elif nee_area:
            es = em.sample(scene, hit.p, rng.next_float32(),
                           Array2f(rng.next_float32(), rng.next_float32()), go_on)
            shadow = em.shadow_ray(es, hit.p, hit.n)
            f, pdf_b = bsdf.eval_pdf(m, ns, wi, shadow.d, go_on, lobes)
            ok = go_on & (es.pdf > 0) & (dr.max(f) > 0) & sh.visible(hit, ns, shadow.d)
            ok &= ~scene.geometry.occluded(shadow, ok)
            w = mis_power(es.pdf, pdf_b)
            s.L += dr.select(ok, s.beta * f * es.Le * w / es.pdf, 0.0)
        # ---- Continue the path: sample the surface mixture ----
        bs = bsdf.sample(m, ns, wi, rng.next_float32(),
                         Array2f(rng.next_float32(), rng.next_float32()), go_on)
        if sh.need_dp:
            bs.valid &= sh.visible(hit, ns, bs.wo) | bs.delta
        cont = go_on & bs.valid
        if whitted_only:
            cont &= bs.delta
        weight = bs.weight
        if pf.on:
            glossy, weight = pf.choose_smooth(bsdf, m, ns, wi, bs.wo, bs.weight, bs.pdf,
                                              hash_uniform(rng.state, 0x1F3D5B79), cont)
            s.q = dr.select(cont, pf.eye_step_lobe(s.q, bs.delta, glossy), s.q)
            cont &= pf.alive(s.q)
        advance(s, hit, bs, weight, cont, rng)
        return s, rng

    s = PathState(ray.o, ray.d, Color3f(1.0), Color3f(0.0), Float(1.0), UInt32(0),
                  Float(0.0), Bool(True), ray.o, pf.eye_start(), Bool(active))
    start = UInt64(rng.state)
    longest = pf.rev.longest() if pf.on and pf.prune else None
    if longest is not None:
        # A finite language: at most max_depth segments, so the loop is unrolled and
        # its last segment compiles no next-event estimation and no sampling.
        for d in range(max_depth):
            s, rng = body(s, rng, last=d == max_depth - 1)
    else:
        s, rng = dr.while_loop((s, rng), lambda s, rng: s.active, body,
                               labels=("state", "rng"), label="rtref.path")
    if pf.on:  # (not without an expression: plain renders keep their random streams)
        end_sample(rng, start)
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
        from rtref.integrators.prb import replay  # TODO(merge): top-level once prb imports common

        return replay(scene, ray, sampler, self.options.max_depth, active, dL, radiance)
