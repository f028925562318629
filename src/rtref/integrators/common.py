"""Light transport the eye-path integrators share (path, its replay, the photon passes'
direct light, Whitted): Russian roulette and the path state's update, the power
heuristic, and the three estimates a vertex contributes, in the manner of Mitsuba's
``path`` plugin:

- :func:`emitted`: light seen along a ray (the environment where it escapes, a colour or
  a map, an emitting surface's front where it lands), weighted by MIS against next-event
  estimation;
- :func:`point_lights`: next-event estimation to every delta light, point, spot or
  directional (no MIS);
- :func:`emitter_nee`: next-event estimation of one emitter strategy, weighted by MIS
  against the BSDF.

Each estimate adds to the radiance ``L`` it is given, term after term, in the order the
terms were always summed (float addition is not associative, and the images are compared
bit for bit). Masks are computed from detached values and densities are detached: a
mask has no derivative, and the derivative of ``E[f / p]`` with samples drawn from ``p``
is ``E[df / p]`` (Vicini et al. 2021), so the replay of :mod:`rtref.integrators.prb`
evaluates the same expressions with its values attached.
"""

from __future__ import annotations

from typing import NamedTuple

from rtref.core.backend import PCG32, Array2f, Array3f, Bool, Color3f, Float, UInt32, dr
from rtref.device.lights import spot_emission
from rtref.geometry.ray import INF, Ray, spawn_ray, spawn_ray_to

RR_DEPTH = 5  # as Mitsuba's path integrator's rr_depth


def mis_power(a: Float, b: Float) -> Float:
    """Power heuristic weight of strategy ``a`` against ``b`` (Veach 1997),
    ``a^2 / (a^2 + b^2)`` computed as ``1 / (1 + (b / a)^2)``: the densities of a small
    or distant emitter exceed float32's square root of its range (a cone density of
    1e20 from a point on an infinite plane far from a sphere light), where ``a^2 /
    (a^2 + b^2)`` is ``inf / inf``, a NaN that poisons the pixel. Both infinite: 1/2."""
    r = b / a
    w = dr.rcp(1.0 + r * r)
    return dr.select(a > 0, dr.select(dr.isnan(w), 0.5, w), 0.0)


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
    """Move path state ``s`` (the path tracer's or the replay's) past vertex ``hit``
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


class BsdfStrategy(NamedTuple):
    """The BSDF sample that found a ray, as MIS weighs it against next-event estimation:
    its solid angle density ``pdf`` at ``origin``, and whether it was a delta lobe (or
    the camera: ``delta`` is then true, weight 1; None: never a delta)."""

    pdf: Float
    origin: Array3f
    delta: Bool | None = None

    def weight(self, pdf_light: Float) -> Float:
        w = mis_power(self.pdf, pdf_light)
        return w if self.delta is None else dr.select(self.delta, 1.0, w)


# ---- The next vertex of an eye path ----

def trace(scene, o: Array3f, d: Array3f, active: Bool):
    """The next vertex of an eye path from ``o`` along ``d``: its closest hit (with uv and
    surface tangents where the scene's textures or bump maps need them), the direction
    ``wi`` back toward ``o``, and the material row there (before textures and bump maps
    apply: emission reads it)."""
    sh = scene.shading
    hit = scene.geometry.intersect(Ray(o, d, Float(INF)), active, sh.need_uv, sh.need_dp)
    return hit, -d, scene.materials.at(hit.material, hit.valid, scene.effects)


# ---- Emitted light along a ray ----

def emitted(scene, hit, m, wi: Array3f, beta: Color3f, active: Bool, L: Color3f,
            mis: BsdfStrategy | None = None) -> Color3f:
    """``L`` plus the light seen along a ray that hit ``hit`` (material ``m`` there,
    ``wi`` pointing back along the ray), times the throughput ``beta``.

    ``L += beta Le_env w_env`` where the ray escaped, then ``L += beta Le w`` where it
    landed on an emitter's front. With ``mis`` (the BSDF sample that traced the ray), the
    weights are the power heuristic against the emitter strategy that next-event
    estimation would have used (``em.pdf_hit``: the density of the hit point, as a solid
    angle density at ``mis.origin``); without, no strategy competes and nothing is
    weighted. ``m`` may be None where the scene has no emitting surface.
    """
    fx, em = scene.effects, scene.emitters
    if fx.background and em.envmap is not None:
        # The map's radiance from the escaped ray's direction, -wi; its density under
        # next-event estimation is that of the map's sampler.
        escaped = active & ~hit.valid
        Le = beta * em.envmap.eval(-wi, escaped)
        if mis is not None:
            Le = Le * mis.weight(dr.detach(em.pdf_env_map(-wi, escaped)))
        L = L + dr.select(escaped, Le, 0.0)
    elif fx.background:
        escaped = active & ~hit.valid
        Le = beta * scene.background
        if mis is not None and em.environment:
            Le = Le * mis.weight(Float(em.pdf_env()))
        L = L + dr.select(escaped, Le, 0.0)
    if fx.emitters:
        front = active & hit.valid & (dr.dot(hit.n, wi) > 0)
        Le = beta * m.emission
        if mis is not None and em.area:
            Le = Le * mis.weight(em.pdf_hit(scene, hit, mis.origin, front))
        L = L + dr.select(front, Le, 0.0)
    return L


# ---- Next-event estimation ----

def point_lights(scene, bsdf, hit, m, ns: Array3f, wi: Array3f, active: Bool, L: Color3f,
                 beta: Color3f | None = None, lobes=None) -> Color3f:
    """``L`` plus the light of every delta light a shadow ray reaches from ``hit``,
    through the smooth lobes toward ``wi`` (shading normal ``ns``)::

        L += sum_lights f(wi, wo) |cos theta_o| I s(theta') / r^2

    with ``s = 1`` for a point light and the spot's falloff for a spot
    (:func:`rtref.device.lights.spot_emission`); a directional light adds
    ``f(wi, wo) |cos theta_o| E`` (:func:`_directional`).

    times the throughput ``beta`` where given. ``lobes``: the (D, G) masks of a light
    path expression. The two forms round differently: with a throughput the falloff is
    folded into the lobes' value before the product, as the path tracer and its replay
    have always evaluated it (``beta f / r^2 I``); without one (the direct light of the
    photon passes and Whitted's), ``f I / r^2``.
    """
    sh = scene.shading
    for i in range(scene.lights.count):
        light = scene.lights.row(i)
        if light.kind == "directional":
            L = _directional(scene, bsdf, hit, m, ns, wi, active, L, beta, lobes, light)
            continue
        pos, intensity = light.position, light.intensity
        shadow, dist = spawn_ray_to(hit.p, hit.n, pos)
        f = bsdf.eval(m, ns, wi, shadow.d, active, lobes)
        if light.kind == "spot":
            # Mitsuba's spot: I s(theta') / r^2, theta' between the axis and the
            # direction from the light to the surface (times its projected image).
            intensity = intensity * spot_emission(light, shadow.d)
        if beta is not None:
            f = f * dr.rcp(dist * dist)
        lit = active & (dr.max(dr.detach(f)) > 0) & sh.visible(hit, ns, shadow.d)
        lit &= ~scene.geometry.occluded(shadow, lit)
        value = f * intensity / (dist * dist) if beta is None else beta * f * intensity
        L = L + dr.select(lit, value, 0.0)
    return L


def _directional(scene, bsdf, hit, m, ns, wi, active, L, beta, lobes, light) -> Color3f:
    """``L`` plus the light of directional light ``light``: irradiance ``E`` arriving
    along its axis, ``L += f(wi, wo) |cos theta_o| E`` with ``wo = -axis`` where a shadow
    ray toward infinity escapes (Mitsuba's ``directional``: no falloff)."""
    wo = -light.axis
    shadow = spawn_ray(hit.p, hit.n, wo)
    f = bsdf.eval(m, ns, wi, wo, active, lobes)
    lit = active & (dr.max(dr.detach(f)) > 0) & scene.shading.visible(hit, ns, wo)
    lit &= ~scene.geometry.occluded(shadow, lit)
    value = f * light.intensity if beta is None else beta * f * light.intensity
    return L + dr.select(lit, value, 0.0)


def emitter_nee(scene, bsdf, hit, m, ns: Array3f, wi: Array3f, rng: PCG32, active: Bool,
                L: Color3f, beta: Color3f | None = None, lobes=None,
                smooth_share: Float | None = None, pruned: bool = False) -> Color3f:
    """``L`` plus next-event estimation of one emitter strategy (an emitting sphere or
    cylinder, or the environment, chosen uniformly) from ``hit``::

        L += beta f(wi, wo) |cos theta_o| Le w / p_light,  w = p_light^2 / (p_light^2 + p_bsdf^2)

    with ``p_bsdf`` the density with which the BSDF strategy would have found ``wo``.
    Draws three random numbers (the strategy, then the point). ``beta``: the
    throughput (None: 1). ``lobes``: the (D, G) masks of a light path expression (the
    value is split by type, the weight is not). ``smooth_share``: where the competing
    BSDF strategy draws from the smooth lobes alone (chosen with probability ``c_s``),
    its density is ``p_bsdf / c_s``. ``pruned``: the caller knows no such light is
    accepted; the random numbers are drawn all the same, so what follows draws the
    numbers it would have.
    """
    u1 = rng.next_float32()
    u2 = Array2f(rng.next_float32(), rng.next_float32())
    if pruned:
        return L
    em, sh = scene.emitters, scene.shading
    es = em.sample(scene, hit.p, u1, u2, active)
    shadow = em.shadow_ray(es, hit.p, hit.n)
    f, pdf_b = bsdf.eval_pdf(m, ns, wi, shadow.d, active, lobes)
    pdf_e, pdf_b = dr.detach(es.pdf), dr.detach(pdf_b)
    if smooth_share is not None:
        pdf_b = pdf_b / smooth_share
    ok = active & (pdf_e > 0) & (dr.max(dr.detach(f)) > 0) & sh.visible(hit, ns, shadow.d)
    ok &= ~scene.geometry.occluded(shadow, ok)
    w = mis_power(pdf_e, pdf_b)
    value = f if beta is None else beta * f
    return L + dr.select(ok, value * es.Le * w / pdf_e, 0.0)
