"""Direct light at a smooth vertex for the photon-mapping eye passes (photon, sppm).

Point lights by shadow rays. Emitting surfaces and the environment by two strategies
combined with the power heuristic, as in the path tracer: next-event estimation (one
emitter strategy) and one direction sampled from the smooth lobes. The second strategy
is the only one that finds emitting planes and CSG parts (not sampled by area), so
without it their direct light would be missing (direct light is never read from a map).

``lobes``: the (D, G) masks of a light path expression (rtref.lpe.filter): the value of
each strategy is split by lobe type, its MIS weight is not. ``pruned``: the caller knows
no direct light is accepted; only the random numbers are drawn (same stream after).
"""

from __future__ import annotations

from rtref.core.backend import PCG32, Array2f, Bool, Color3f, dr
from rtref.geometry.ray import spawn_ray
from rtref.integrators.common import BsdfStrategy, emitted, emitter_nee, point_lights


def direct_light(scene, bsdf, hit, m, ns, wo, rng: PCG32, active: Bool, lobes=None,
                 pruned: bool = False) -> Color3f:
    """Direct light toward ``wo`` through the smooth lobes (see the module docstring)."""
    L = Color3f(0.0)
    fx, sh, em = scene.effects, scene.shading, scene.emitters
    if pruned:
        if fx.emitters or fx.background:
            for _ in range(6 if em.strategies else 3):
                rng.next_float32()
        return L
    L = point_lights(scene, bsdf, hit, m, ns, wo, active, L, lobes=lobes)
    if not (fx.emitters or fx.background):
        return L
    # The BSDF strategy draws from the smooth lobes alone: density pdf / c_s.
    c_s = dr.maximum(bsdf.smooth_weight(m), 1e-12)
    # ---- Strategy 1: next-event estimation of one emitter strategy ----
    if em.strategies:
        L = emitter_nee(scene, bsdf, hit, m, ns, wo, rng, active, L, lobes=lobes,
                        smooth_share=c_s)
    # ---- Strategy 2: a direction from the smooth lobes, seeing an emitter ----
    bs = bsdf.sample(m, ns, wo, rng.next_float32() * c_s,
                     Array2f(rng.next_float32(), rng.next_float32()), active)
    go = active & bs.valid & ~bs.delta & sh.visible(hit, ns, bs.wo)
    ray = spawn_ray(hit.p, hit.n, bs.wo)
    g = scene.geometry.intersect(ray, go)
    q = bs.pdf / c_s
    weight = bs.weight * c_s  # f cos / q
    if lobes is not None:
        weight = bsdf.eval(m, ns, wo, bs.wo, go, lobes) / dr.maximum(q, 1e-30)
    mg = scene.materials.at(g.material, g.valid, fx) if fx.emitters else None
    return emitted(scene, g, mg, -bs.wo, weight, go, L, BsdfStrategy(q, hit.p))
