"""The Whitted ray tracer of the report (4.1, 5.4), made physical.

Direct light from every delta light (point, spot, directional:
:func:`rtref.integrators.common.point_lights`) through the smooth lobes (diffuse and
normalised Phong), with a shadow ray each; mirror and dielectric rays followed recursively, each
branch weighted by its lobe's weight (and Fresnel's split for the dielectric) until a
branch's importance, the largest channel of the product of the weights along it, falls
below ``IMPORTANCE_CUTOFF`` or the path reaches ``max_depth`` segments. Escaping camera,
mirror and refraction rays see the background; the smooth lobes are lit by the point
lights alone (scene format, "background").

The recursion is a wavefront: one Dr.Jit loop over all rays of a pass, with per-lane
slots for the branches not yet taken (a dielectric splits a ray in two).

``paths`` (:class:`rtref.lpe.filter.PathFilter`): each branch carries the reversed DFA's
state; emitted and background light count where ``L`` is accepted after it, point lights
where ``D L`` or ``G L`` is (per lobe), and a branch appends ``S``; a branch in the dead
state is not followed.
Depth counts segments like Mitsuba's ``max_depth``: the camera ray is segment 1; light
reached through segment ``s`` counts while ``s <= max_depth``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtref.core.backend import Array3f, Bool, Color3f, Float, UInt32, dr
from rtref.device.scene import DeviceScene
from rtref.geometry.ray import Ray, offset_origin
from rtref.geometry.scene_geometry import Hit
from rtref.integrators.base import Integrator
from rtref.integrators.common import emitted, point_lights, trace
from rtref.lpe import S_
from rtref.lpe.filter import PathFilter
from rtref.materials.bsdf import SurfaceBSDF
from rtref.materials.surface import Material, fresnel_dielectric, reflect, refract

IMPORTANCE_CUTOFF = 1e-3


@dataclass
class Branch:
    """A ray still to be traced: origin, direction, weight, and its segment number."""

    o: Array3f = field(default_factory=Array3f)
    d: Array3f = field(default_factory=Array3f)
    beta: Color3f = field(default_factory=Color3f)
    depth: UInt32 = field(default_factory=UInt32)
    q: UInt32 = field(default_factory=UInt32)  # DFA state (rtref.lpe.filter)


def shade(scene: DeviceScene, br: Branch, max_depth: int, active: Bool,
          pf: PathFilter | None = None):
    """Trace one branch: its emitted, background and direct light, and the hit.

    Direct light is ``L = sum_lights f(wo, wi) I cos(theta) / r^2`` over the point lights
    a shadow ray reaches, with ``theta`` measured from the shading normal ``ns``, turned
    toward the viewer (the opaque lobes are two-sided).
    """
    fx, sh = scene.effects, scene.shading
    pf = pf or PathFilter(None)
    bsdf = SurfaceBSDF(fx)
    hit, wo, m = trace(scene, br.o, br.d, active)
    m, ns = sh.apply(hit, m, wo, hit.valid)
    L = Color3f(0.0)
    # ---- Emitted light along the ray (no MIS: no strategy samples emitters) ----
    if pf.needs("L"):
        L = emitted(scene, hit, m, wo, br.beta, active & pf.sees_light(br.q), L)
    # ---- Point lights through the smooth lobes ----
    if fx.point_lights and bsdf.smooth and pf.needs("DL", "GL"):
        lit = hit.valid & (br.depth + 1 <= max_depth)
        L += br.beta * point_lights(scene, bsdf, hit, m, ns, wo, lit, Color3f(0.0),
                                    lobes=pf.nee_lobes(br.q))
    return L, hit, m, ns


def continuations(scene: DeviceScene, br: Branch, hit: Hit, m: Material, ns: Array3f,
                  active: Bool):
    """The mirror-direction and the transmitted branch of a hit, each with its weight.

    The mirror lobe and the dielectric's Fresnel reflection share one direction, so a
    hit spawns at most two rays: reflected with ``k_r + k_t F`` and transmitted with
    ``k_t (1 - F) (eta_i / eta_t)^2`` (radiance is compressed into the denser medium, as
    in Mitsuba's ``dielectric``). Directions follow the shading normal ``ns``; origins
    are offset along the geometric one.
    """
    fx, sh = scene.effects, scene.shading
    d, n = br.d, ns
    w_r = m.kr if fx.mirror else Float(0.0)
    w_h = None  # Mitsuba's thin dielectric: straight through (rtref.materials.mitsuba_lobes)
    if fx.conductor or fx.plastic or fx.thin:
        w_r, w_h = SurfaceBSDF(fx).specular_split(m, n, d, w_r)
    d_r = reflect(d, n)
    refl = Branch(offset_origin(hit.p, hit.n, d_r), d_r, br.beta * w_r, br.depth + 1, br.q)
    if not fx.dielectric:
        if w_h is not None:
            return _masked(sh, hit, ns, refl), _masked(sh, hit, ns, Branch(
                offset_origin(hit.p, hit.n, d), d, br.beta * w_h, br.depth + 1, br.q))
        return _masked(sh, hit, ns, refl), None
    cos_i = -dr.dot(d, n)
    F, cos_t, eta_it = fresnel_dielectric(cos_i, m.eta)
    refl.beta = br.beta * (w_r + m.kt * F)
    d_t = refract(d, n, cos_i, cos_t, eta_it)
    scale = m.kt * (1.0 - F) / (eta_it * eta_it)
    if w_h is not None:  # a surface has one of the two (rtref.device.effects)
        d_t, scale = dr.select(m.kh > 0, d, d_t), scale + w_h
    trans = Branch(offset_origin(hit.p, hit.n, d_t), d_t, br.beta * scale, br.depth + 1,
                   br.q)
    return _masked(sh, hit, ns, refl), _masked(sh, hit, ns, trans)


def _masked(sh, hit: Hit, ns: Array3f, br: Branch) -> Branch:
    """``br`` with no weight where its direction lies on different sides of the hit's
    unmapped and its bump- or normal-mapped normal (Mitsuba's bumpmap and normalmap drop
    such samples, delta ones included; rtref.materials.shading.Shading.visible)."""
    if sh.need_dp:
        br.beta = dr.select(sh.visible(hit, ns, br.d), br.beta, 0.0)
    return br


def _important(br: Branch) -> Bool:
    return dr.max(br.beta) > IMPORTANCE_CUTOFF


def radiance(scene: DeviceScene, ray: Ray, max_depth: int, active: Bool,
             paths: PathFilter | None = None) -> Color3f:
    """Radiance along the camera rays ``ray`` (the Whitted estimate; no randomness)."""
    pf = paths or PathFilter(None)
    max_depth = pf.max_depth(max_depth)
    first = Branch(ray.o, ray.d, Color3f(1.0), UInt32(1), pf.eye_start())
    if not scene.effects.specular or max_depth < 2 or not pf.uses("S"):
        return shade(scene, first, max_depth, active, pf)[0]

    # ---- Loop state ----
    # Branches not taken yet: at most one per depth level (the transmitted ray pushed at
    # depth d - 1 has depth d), so level d has its own slot and ``waiting[d]`` flag, and
    # the deepest waiting branch is the next one (depth-first order). Plain loop state,
    # not a local-memory stack: Dr.Jit 1.5's LLVM backend lost masked writes to local
    # memory in this loop when lanes wrote different slots (the CSG lens test).
    levels = range(2, max_depth + 1)
    slots = [Branch(Array3f(0.0), Array3f(0.0), Color3f(0.0), UInt32(d), UInt32(0))
             for d in levels]
    waiting = [Bool(False) for _ in levels]
    L = Color3f(0.0)  # radiance gathered so far
    # (and ``br``, the branch being traced, starts as ``first``)

    def body(active, br, L, slots, waiting):
        Lb, hit, m, ns = shade(scene, br, max_depth, active, pf)
        L += Lb
        # ---- Specular continuations ----
        go_on = active & hit.valid & (br.depth + 1 <= max_depth)
        q_s = pf.eye_step(br.q, S_)
        go_on &= pf.alive(q_s)
        refl, trans = continuations(scene, br, hit, m, ns, go_on)
        refl.q = q_s
        if trans is not None:
            trans.q = q_s
        go_r = go_on & _important(refl)
        nxt = refl
        if trans is not None:
            go_t = go_on & _important(trans)
            # Follow the reflection, keep the transmission for later (or follow it alone).
            push = go_r & go_t
            for k, d in enumerate(levels):
                here = push & (trans.depth == d)
                slots[k] = dr.select(here, trans, slots[k])
                waiting[k] = waiting[k] | here
            nxt = dr.select(go_r, refl, trans)
            go_r |= go_t
        # ---- Take the deepest waiting branch where this one ends ----
        pop = active & ~go_r
        found = Bool(False)
        for k in reversed(range(len(slots))):
            take = pop & waiting[k] & ~found
            nxt = dr.select(take, slots[k], nxt)
            waiting[k] = waiting[k] & ~take
            found |= take
        return go_r | found, nxt, L, slots, waiting

    # The number of branches is bounded by the importance cutoff, not by a constant.
    _, _, L, _, _ = dr.while_loop(
        (active, first, L, slots, waiting), lambda active, *_: active, body,
        labels=("active", "br", "L", "slots", "waiting"), label="rtref.whitted")
    return L


class Whitted(Integrator):
    """Whitted's ray tracer (the module docstring), deterministic and differentiable by
    Dr.Jit's loop AD."""

    name = "whitted"
    differentiable = True
    deterministic = True
    adjoint_by_loop_ad = True
    misses = ("Whitted's ray tracer follows only L [DG] S* E from point lights and "
              "L S* E from emitters")
    auto_reason = "Whitted's ray tracer computes every such path, deterministically"

    @staticmethod
    def estimates(types) -> list[str]:
        spec = "S*" if "S" in types.all else ""
        parts = [f"L{spec}E"] if types.soft else []
        if types.point_lights and types.smooth:
            parts.append(f"L[{types.smooth}]{spec}E")
        return parts

    def sample(self, scene, ray, sampler, active):
        return radiance(scene, ray, self.options.max_depth, active, self.paths)
