"""Next-event estimation of direct light, shared by the photon-mapping eye passes."""

from __future__ import annotations

from rtref.backend import PCG32, Array2f, Bool, Color3f, dr
from rtref.geometry.ray import INF, Ray, spawn_ray, spawn_ray_to


def direct_light(scene, bsdf, hit, m, ns, wo, rng: PCG32, active: Bool) -> Color3f:
    """Next-event estimation of direct light (no MIS: the smooth lobes are not sampled)."""
    L = Color3f(0.0)
    sh = scene.shading
    for i in range(scene.lights.count):
        pos, intensity = scene.lights.at(i)
        shadow, dist = spawn_ray_to(hit.p, hit.n, pos)
        f = bsdf.eval(m, ns, wo, shadow.d, active)
        lit = active & (dr.max(f) > 0) & sh.visible(hit, ns, shadow.d)
        lit &= ~scene.geometry.occluded(shadow, lit)
        L += dr.select(lit, f * intensity / (dist * dist), 0.0)
    em = scene.emitters
    if em.strategies:
        es = em.sample(scene, hit.p, rng.next_float32(),
                       Array2f(rng.next_float32(), rng.next_float32()), active)
        shadow, _ = spawn_ray_to(hit.p, hit.n, es.p)
        if em.environment:
            env_ray = spawn_ray(hit.p, hit.n, es.p)
            shadow = Ray(dr.select(es.is_env, env_ray.o, shadow.o),
                         dr.select(es.is_env, es.p, shadow.d),
                         dr.select(es.is_env, INF, shadow.tmax))
        f = bsdf.eval(m, ns, wo, shadow.d, active)
        ok = active & (es.pdf > 0) & (dr.max(f) > 0) & sh.visible(hit, ns, shadow.d)
        ok &= ~scene.geometry.occluded(shadow, ok)
        L += dr.select(ok, f * es.Le / es.pdf, 0.0)
    return L
