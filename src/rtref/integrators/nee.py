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

from rtref.core.backend import PCG32, Array2f, Bool, Color3f, Float, dr
from rtref.geometry.ray import spawn_ray, spawn_ray_to
from rtref.integrators.path import mis_power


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
    for i in range(scene.lights.count):
        pos, intensity = scene.lights.at(i)
        shadow, dist = spawn_ray_to(hit.p, hit.n, pos)
        f = bsdf.eval(m, ns, wo, shadow.d, active, lobes)
        lit = active & (dr.max(f) > 0) & sh.visible(hit, ns, shadow.d)
        lit &= ~scene.geometry.occluded(shadow, lit)
        L += dr.select(lit, f * intensity / (dist * dist), 0.0)
    if not (fx.emitters or fx.background):
        return L
    # The BSDF strategy draws from the smooth lobes alone: density pdf / c_s.
    c_s = dr.maximum(bsdf.smooth_weight(m), 1e-12)
    # ---- Strategy 1: next-event estimation of one emitter strategy ----
    if em.strategies:
        es = em.sample(scene, hit.p, rng.next_float32(),
                       Array2f(rng.next_float32(), rng.next_float32()), active)
        shadow = em.shadow_ray(es, hit.p, hit.n)
        f, pdf_b = bsdf.eval_pdf(m, ns, wo, shadow.d, active, lobes)
        ok = active & (es.pdf > 0) & (dr.max(f) > 0) & sh.visible(hit, ns, shadow.d)
        ok &= ~scene.geometry.occluded(shadow, ok)
        L += dr.select(ok, f * es.Le * mis_power(es.pdf, pdf_b / c_s) / es.pdf, 0.0)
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
    if fx.background:
        w = mis_power(q, Float(em.pdf_env())) if em.environment else Float(1.0)
        L += dr.select(go & ~g.valid, weight * scene.background * w, 0.0)
    if fx.emitters:
        mg = scene.materials.at(g.material, g.valid, fx)
        front = go & g.valid & (dr.dot(g.n, -bs.wo) > 0)
        w = mis_power(q, em.pdf_hit(scene, g, hit.p, front)) if em.area else Float(1.0)
        L += dr.select(front, weight * mg.emission * w, 0.0)
    return L
