"""Path replay backpropagation (Vicini, Speierer and Jakob 2021): derivatives of the path
tracer (:mod:`rtref.integrators.path`) in memory that does not grow with path length.

A camera sample is traced twice with the same random numbers. The first pass is the
primal path tracer, detached: it returns the sample's radiance ``L``. The second pass
replays the same path vertex by vertex, with the scene's values attached, and at every
vertex differentiates only what that vertex contributes::

    Lo = Le + Lr_dir + L_rest * f / detach(f)

``Le`` (emitted light seen here, weighted by MIS as in the primal) and ``Lr_dir``
(next-event estimation here) are attached; ``L_rest`` is the radiance the rest of the
path brings, known from the primal (``L`` minus what the vertices so far contributed),
and ``f / detach(f)`` carries the derivative of the sampled event's value (the smooth
lobes' ``f |cos|``, or the chosen delta lobe's weight). Densities stay detached, as the
derivative of ``E[f / p]`` with samples drawn from ``p`` is ``E[df / p]``. In reverse mode
``dr.backward_from(dL * Lo)`` runs inside the loop, so nothing of the path is stored; in
forward mode the ``Lo`` are summed, attached, so that the sample's radiance carries
the tangent (Dr.Jit's symbolic loops propagate forward derivatives).

The estimates at a vertex are the path tracer's (:mod:`rtref.integrators.common`), here
with the scene's values attached. The replay must draw the same random numbers in the
same order as ``path.radiance``
(tests/test_diff.py checks that the replay's primal equals the path tracer's image).
Only the values of :mod:`rtref.ad.params` are differentiable; directions, hit points and
densities are not (see rtref.ad.params for geometry).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtref.core.backend import PCG32, Array2f, Array3f, Bool, Color3f, Float, UInt32, dr
from rtref.device.scene import DeviceScene
from rtref.geometry.ray import Ray
from rtref.integrators.common import (
    BsdfStrategy,
    advance,
    emitted,
    emitter_nee,
    point_lights,
    trace,
)
from rtref.materials.bsdf import SurfaceBSDF
from rtref.materials.surface import fresnel_dielectric


@dataclass
class ReplayState:
    ray_o: Array3f = field(default_factory=Array3f)
    ray_d: Array3f = field(default_factory=Array3f)
    beta: Color3f = field(default_factory=Color3f)  # path throughput (detached)
    L: Color3f = field(default_factory=Color3f)  # radiance still to come (from the primal)
    Lo: Color3f = field(default_factory=Color3f)  # forward mode: sum of Lo, attached
    eta: Float = field(default_factory=Float)
    depth: UInt32 = field(default_factory=UInt32)
    prev_pdf: Float = field(default_factory=Float)
    prev_delta: Bool = field(default_factory=Bool)
    prev_p: Array3f = field(default_factory=Array3f)
    active: Bool = field(default_factory=Bool)


def event_value(bsdf: SurfaceBSDF, m, n: Array3f, wi: Array3f, wo: Array3f, u1: Float,
                delta: Bool, active: Bool) -> Color3f:
    """The value of the event ``bsdf.sample`` chose with ``u1``: ``f |cos|`` of the smooth
    lobes at ``wo``, the mirror's ``k_r``, or the dielectric's ``k_t F`` (reflected) or
    ``k_t (1 - F) / eta^2`` (refracted). Its ratio to the sample's density is the sample's
    weight; attached, it is what the derivative of the weight needs."""
    value = Color3f(0.0)
    if bsdf.smooth:
        value = dr.select(~delta, bsdf.eval(m, n, wi, wo, active), value)
    c_s = bsdf.smooth_weight(m)
    if bsdf.mirror:
        pick = delta & (u1 >= c_s) & (u1 < c_s + m.kr)
        value = dr.select(pick, Color3f(m.kr), value)
    if bsdf.dielectric:
        c_r = c_s + (m.kr if bsdf.mirror else 0.0)
        if bsdf.plastic or bsdf.thin:  # their deltas lie between (rtref.materials.bsdf)
            c_r = bsdf.dielectric_start(m)
        pick = delta & (u1 >= c_r)
        F, _, eta_it = fresnel_dielectric(dr.dot(wi, n), m.eta)
        refl = dr.dot(wo, n) * dr.dot(wi, n) > 0
        v = dr.select(refl, m.kt * F, m.kt * (1.0 - F) / (eta_it * eta_it))
        value = dr.select(pick, Color3f(v), value)
    return value


def _ratio(value: Color3f) -> Color3f:
    """``value / detach(value)``: 1 in value, the relative derivative in gradient."""
    det = dr.detach(value)
    return dr.select(det != 0, value / dr.select(det != 0, det, 1.0), 0.0)


def replay(scene: DeviceScene, ray: Ray, rng: PCG32, max_depth: int, active: Bool,
           dL_image: Color3f | None, primal) -> Color3f:
    """One camera sample's radiance. Reverse mode (``dL_image`` given: the adjoint of
    this sample's radiance): back-propagates into the scene's values and returns the
    primal radiance. Forward mode (None): returns the sum of the vertices' ``Lo``, equal
    to the radiance in value and carrying its derivative (for ``dr.forward_to``).
    ``primal(scene, ray, rng, max_depth, active)``: the path tracer's radiance, whose
    paths this replays."""
    fx = scene.effects
    bsdf = SurfaceBSDF(fx)
    em, sh = scene.emitters, scene.shading
    nee_area = em.strategies > 0 and bsdf.smooth
    nee_points = fx.point_lights > 0 and bsdf.smooth
    reverse = dL_image is not None

    # ---- Primal pass (detached), on a copy of the sampler ----
    rng_replay = PCG32(rng)
    with dr.suspend_grad():
        L_primal = primal(scene, ray, rng, max_depth, active)

    def body(s: ReplayState, rng: PCG32):
        with dr.resume_grad():
            hit, wi, m = trace(scene, s.ray_o, s.ray_d, s.active)
            # ---- Emitted light along the ray (attached) ----
            Le = emitted(scene, hit, m, wi, s.beta, s.active, Color3f(0.0),
                         BsdfStrategy(s.prev_pdf, s.prev_p, s.prev_delta))
            m, ns = sh.apply(hit, m, wi, hit.valid)
            md = dr.detach(m)
            go_on = s.active & hit.valid & (s.depth + 1 < max_depth)
            # ---- Next-event estimation (attached) ----
            Lr_dir = Color3f(0.0)
            if nee_points:
                Lr_dir = point_lights(scene, bsdf, hit, m, ns, wi, go_on, Lr_dir, s.beta)
            if nee_area:
                Lr_dir = emitter_nee(scene, bsdf, hit, m, ns, wi, rng, go_on, Lr_dir, s.beta)
            # ---- Continue: the primal's sample, its value attached ----
            u1 = rng.next_float32()
            u2 = Array2f(rng.next_float32(), rng.next_float32())
            bs = bsdf.sample(md, dr.detach(ns), wi, u1, u2, go_on)
            if sh.need_dp:
                bs.valid &= sh.visible(hit, ns, bs.wo)
            cont = go_on & bs.valid
            value = event_value(bsdf, m, ns, wi, bs.wo, u1, bs.delta, cont)
            L_rest = s.L - dr.detach(Le) - dr.detach(Lr_dir)
            Lr_ind = dr.select(cont, L_rest * _ratio(value), 0.0)
            Lo = Le + Lr_dir + Lr_ind
            if reverse:
                dr.backward_from(dL_image * Lo)
            else:
                s.Lo += Lo
        # ---- Update the loop state, exactly as the primal does ----
        s.L = L_rest
        advance(s, hit, bs, bs.weight, cont, rng)
        return s, rng

    s = ReplayState(ray.o, ray.d, Color3f(1.0), L_primal, Color3f(0.0), Float(1.0),
                    UInt32(0), Float(0.0), Bool(True), ray.o, Bool(active))
    with dr.suspend_grad(when=reverse):
        s, _ = dr.while_loop((s, rng_replay), lambda s, rng: s.active, body,
                             labels=("state", "rng"), label="rtref.prb")
    return L_primal if reverse else s.Lo
