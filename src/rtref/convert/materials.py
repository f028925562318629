"""rtref's surface mixture as a tree of Mitsuba 3 BSDFs.

``f = k_d C/pi + k_s Phong_n + k_r Mirror + k_t Dielectric(eta)`` (scene format) becomes::

    bumpmap(                                  only with a <bumpmap> (normalmap
                                              with a Mitsuba file's normal map)
      blendbsdf(weight = k_t,                 only if 0 < k_t < 1
        twosided(blend of the opaque lobes),  k_d diffuse, k_s Phong, k_r mirror
        dielectric))

``blendbsdf(w, a, b) = (1 - w) a + w b``, so a list of lobes with weights ``w_1 .. w_m``
(summing to ``W``) nests as ``blend(w_m / W, blend(w_1 .. w_m-1), lobe_m)``; lobes of
weight zero are left out. Mitsuba's ``blendbsdf`` picks a child with probability equal
to its weight, as rtref's mixture picks a lobe.

Mixtures of delta and smooth lobes (a mirror or a dielectric with a diffuse or Phong
part) are *not* exact with Mitsuba 3.8 - 3.9.1's ``blendbsdf``: its ``sample`` weights
a delta sample with the smooth lobes' value (:mod:`rtref.convert.mitsuba_plugins`), so
such reflections come out tinted toward the diffuse colour; each such surface is
reported with the size of the error at normal incidence (none for a white diffuse part,
whose ``f / p = 1`` equals the delta's weight). ``plugins=True`` uses the Python BSDF
``rtref_blend`` with the correct weights there (and ``rtref_phong`` for Phong).

Lobe by lobe (Mitsuba 3.9 plugins):

================  ============================================  ======================
rtref             Mitsuba                                       exact?
================  ============================================  ======================
diffuse k_d C/pi  ``diffuse``, ``reflectance`` = C              yes
texture           ``bitmap``, ``raw``, ``to_uv`` (texture.py)   yes (same texels, same
                  ``filter_type`` bilinear or nearest           bilinear, repeat)
mirror            ``conductor``, ``material = "none"``          yes (reflectance 1)
conductor         ``conductor``, ``eta``, ``k``,                yes
(Surface field)   ``specular_reflectance`` (RGB)
plastic k_p       ``plastic``, ``diffuse_reflectance``,         yes
                  ``specular_reflectance``, ``int_ior`` = eta,
                  ``ext_ior`` = 1, ``nonlinear``
thin k_h          ``thindielectric``, ``int_ior`` = thin_eta,   yes
                  ``ext_ior`` = 1; of thin_eta 1: ``mask`` of
                  ``opacity`` 1 - k_h around the rest
rough conductor   ``roughconductor``, ``distribution``,         yes
k_g               ``alpha`` (or ``alpha_u``,
                  ``alpha_v``), ``eta``, ``k``,
                  ``specular_reflectance`` (RGB)
rough plastic     ``roughplastic``, ``distribution``,           yes (the same tables)
k_c               ``alpha``, ``diffuse_reflectance``,
                  ``specular_reflectance``, ``int_ior`` = eta,
                  ``ext_ior`` = 1, ``nonlinear``, ``sample_visible``
rough dielectric  ``roughdielectric``, ``distribution``,        yes (one-sided, outside
k_q               ``alpha`` (or ``alpha_u``,                    the twosided opaque
                  ``alpha_v``), ``int_ior`` = eta,              lobes)
                  ``ext_ior`` = 1, ``sample_visible``
dielectric        ``dielectric``, ``int_ior`` = refraction,     yes
                  ``ext_ior`` = the background's refraction
two-sided opaque  ``twosided`` around the opaque lobes          yes (none where the
                                                                surface is one-sided)
bump map          ``bumpmap``, ``scale`` = height, nested       yes (bump.py), on an
                  1-channel ``bitmap`` of the luminance,        analytic shape; on a
                  ``use_shadowing_function = false``            mesh dp/du is per face
normal map        ``normalmap``, nested RGB ``bitmap``,         yes (bump.py), on the
(Mitsuba reader)  ``use_shadowing_function = false``            shapes the reader takes
mixture           nested ``blendbsdf``                          yes, unless delta and
                                                                smooth lobes mix (above)
Phong_n           ``roughconductor``, ``material = "none"``,    no (below); exact as
                  Beckmann, ``alpha = 1 / sqrt(2 (n + 2))``     ``rtref_phong``
Schlick (model)   ``roughconductor``, GGX, ``alpha = sqrt(r)``, no (below)
                  ``eta = (1 + sqrt C) / (1 - sqrt C)``, k = 0
================  ============================================  ======================

Phong and Schlick have no Mitsuba 3 plugin: their stand-ins, and the errors measured for
them, are :mod:`rtref.convert.approximations`. Images become ``bitmap`` textures in
:mod:`rtref.convert.textures`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from rtref.convert.approximations import phong_alpha, phong_bsdf, schlick_bsdf
from rtref.convert.notes import Notes
from rtref.convert.plugins import rgb
from rtref.convert.textures import Images, bitmap
from rtref.scene.surface import BumpMap, NormalMap, Surface

__all__ = ["surface_bsdf"]


def _alphas(lobe, maps: dict, images: Images, uv_map) -> dict:
    """A rough lobe's ``alpha``, or ``alpha_u`` and ``alpha_v`` where it is anisotropic;
    each a grey ``bitmap`` where ``maps`` (its ParamMaps by name) has it textured."""
    def one(name: str, v: float):
        return bitmap(maps[name], images, uv_map, grey=True) if name in maps else float(v)

    if lobe.alpha_v is None:
        return {"alpha": one("alpha", lobe.alpha)}
    return {"alpha_u": one("alpha", lobe.alpha), "alpha_v": one("alpha_v", lobe.alpha_v)}



def _blend(lobes: list[tuple[float, dict, bool]], plugins: bool) -> tuple[dict, bool]:
    """Nested blends of ``(weight, bsdf, delta)`` lobes, normalised to their sum.

    Returns the tree and whether a ``blendbsdf`` in it mixes delta lobes with smooth
    ones (biased in Mitsuba 3.8 - 3.9.1, :mod:`rtref.convert.mitsuba_plugins`); with
    ``plugins`` such a node is an ``rtref_blend`` instead.
    """
    lobes = [lobe for lobe in lobes if lobe[0] > 0.0]
    if len(lobes) == 1:
        return lobes[0][1], False
    total = sum(w for w, _, _ in lobes)
    *rest, (w_last, b_last, d_last) = lobes
    inner, biased = _blend(rest, plugins)
    mixed = any(d != d_last for _, _, d in rest)
    kind = "rtref_blend" if (mixed and plugins) else "blendbsdf"
    return ({"type": kind, "weight": float(w_last / total), "bsdf_0": inner,
             "bsdf_1": b_last}, biased or (mixed and not plugins))


def _mean_colour(s: Surface) -> np.ndarray:
    if s.texture is not None:
        return np.asarray(s.texture.pixels, np.float64).reshape(-1, np.shape(
            s.texture.pixels)[-1])[:, :3].mean(axis=0)
    return np.asarray(s.color, np.float64)


def _delta_weight_note(s: Surface, background_ior: float, notes: Notes, where: str) -> None:
    """Report Mitsuba's blendbsdf bias (mitsuba_plugins) with its size at normal
    incidence: a delta sample of probability P weighs ``(k P + S_f) / (k P + S_p)``
    instead of 1, ``S_f``, ``S_p`` the smooth lobes' weighted value and density there."""
    kd, ks, kr, kt = s.kd, s.ks, s.kr, s.kt
    C = _mean_colour(s) if s.model != "schlick" else np.ones(3)
    q = 1.0 / (4.0 * math.pi * phong_alpha(s.exponent) ** 2)  # Beckmann peak, f = p
    S_f, S_p = kd * C / math.pi + ks * q, kd / math.pi + ks * q
    p = s.plastic if s.kp > 0.0 else None
    if p is not None:  # its smooth part, with Mitsuba's sampling share at normal incidence
        from rtref.materials.mitsuba_lobes import plastic_diffuse

        F0, w = ((p.eta - 1.0) / (p.eta + 1.0)) ** 2, p.sampling_weight
        share = (1.0 - F0) * (1.0 - w) / (F0 * w + (1.0 - F0) * (1.0 - w))
        S_f = S_f + s.kp * plastic_diffuse(p.diffuse, p.eta, p.nonlinear) * (
            1.0 - F0) ** 2 / math.pi
        S_p = S_p + s.kp * share / math.pi
    g = s.rough if s.kg > 0.0 else None
    if g is not None:  # the peak: D(n) = 1 / (pi alpha^2), G = 1, f = F(1) p
        eta, k = np.asarray(g.eta, np.float64), np.asarray(g.k, np.float64)
        F = np.asarray(g.specular) * ((eta - 1) ** 2 + k * k) / ((eta + 1) ** 2 + k * k)
        q_g = s.kg / (4.0 * math.pi * max(g.alpha, 1e-4) ** 2)
        S_f, S_p = S_f + q_g * F, S_p + q_g
    worst = []
    if kr > 0.0:
        worst.append(("mirror reflections", (kr + S_f) / (kr + S_p)))
    if kt > 0.0:
        eta = s.ior / background_ior
        P = kt * ((eta - 1.0) / (eta + 1.0)) ** 2
        worst.append(("dielectric reflections", (P + S_f) / (P + S_p)))
    if p is not None:
        P = s.kp * F0 * np.mean(p.specular)
        worst.append(("plastic coat reflections", (P + S_f) / (P + S_p)))
    if s.kh > 0.0 and s.thin_eta != 1.0:  # index 1: a mask, no blend
        R = ((s.thin_eta - 1.0) / (s.thin_eta + 1.0)) ** 2
        P = s.kh * 2.0 * R / (1.0 + R)
        worst.append(("thin dielectric reflections", (P + S_f) / (P + S_p)))
    if ks == 0.0 and g is None and all(np.all(np.abs(w - 1.0) < 1e-6) for _, w in worst):
        return  # a white diffuse lobe: f / p = 1 = the delta's weight at every angle
    text = ", ".join(f"{what} x{tuple(round(float(v), 3) for v in w)}" for what, w in worst)
    notes.warn(f"{where}: mixes delta lobes with diffuse/glossy ones; Mitsuba 3.8 - 3.9.1's "
               f"blendbsdf weights delta samples with the smooth lobes' value (commit "
               f"bcc10a142; rtref.convert.mitsuba_plugins): at normal incidence {text} "
               f"(RGB) instead of x1; convert with plugins=True for an exact rtref_blend")


def surface_bsdf(s: Surface, background_ior: float, notes: Notes, where: str,
                 images: Images, uv_map: np.ndarray | None = None,
                 plugins: bool = False) -> dict:
    """The BSDF tree of ``s`` (module docstring). ``uv_map``: the shape's uv to rtref's
    (u, v) as a 3x3 affine matrix (None: the same). ``plugins``: use ``rtref_phong`` and
    ``rtref_blend`` (rtref.convert.mitsuba_plugins), which make Phong and mixtures of
    delta and smooth lobes exact. Approximations go to ``notes``."""
    if s.mix is not None:
        return _bump_of(s, _mix(s, background_ior, notes, where, images, uv_map, plugins),
                        images, uv_map)
    kd, ks, kr, kt = s.kd, s.ks, s.kr, s.kt
    opaque: list[tuple[float, dict, bool]] = []

    def maps(lobe: str) -> dict:  # the lobe's textured parameters by name
        return {p.name: p.map for p in s.param_maps if p.lobe == lobe}

    def base(p) -> dict:  # a plastic's base: the surface's texture where it is textured
        return bitmap(s.texture, images, uv_map) if p.textured else rgb(p.diffuse)

    # the texture is C unless a plastic's base takes it (rtref.materials.shading)
    plastic_texture = any(x is not None and k > 0 and x.textured for k, x in (
        (s.kp, s.plastic), (s.kc, s.rough_plastic)))
    if kd > 0.0:
        colour = (bitmap(s.texture, images, uv_map)
                  if s.texture is not None and not plastic_texture else rgb(s.color))
        if s.model == "schlick":
            opaque.append((kd, schlick_bsdf(s, colour, notes, where), False))
        else:
            opaque.append((kd, {"type": "diffuse", "reflectance": colour}, False))
    if ks > 0.0:
        if plugins:
            opaque.append((ks, {"type": "rtref_phong", "exponent": float(s.exponent)},
                           False))
        else:
            opaque.append((ks, phong_bsdf(s, notes, where), False))
    if kr > 0.0:
        c = s.conductor
        opaque.append((kr, {"type": "conductor", "material": "none"} if c is None else {
            "type": "conductor", "eta": rgb(c.eta), "k": rgb(c.k),
            "specular_reflectance": rgb(c.specular)}, True))
    if s.kg > 0.0 and s.rough is not None:
        g = s.rough
        opaque.append((s.kg, {"type": "roughconductor", "distribution": g.distribution,
                              **_alphas(g, maps("rough"), images, uv_map), "eta": rgb(g.eta),
                              "k": rgb(g.k),
                              "specular_reflectance": rgb(g.specular)}, False))
    if s.kc > 0.0 and s.rough_plastic is not None:
        c = s.rough_plastic
        opaque.append((s.kc, {"type": "roughplastic", "distribution": c.distribution,
                              "alpha": float(c.alpha), "diffuse_reflectance": base(c),
                              "specular_reflectance": rgb(c.specular),
                              "int_ior": float(c.eta), "ext_ior": 1.0,
                              "nonlinear": bool(c.nonlinear),
                              "sample_visible": bool(c.sample_visible)}, False))
    if s.kp > 0.0 and s.plastic is not None:
        p = s.plastic
        # A delta and a smooth part: mixed with any other lobe, a blend mixes both kinds.
        opaque.append((s.kp, {"type": "plastic", "diffuse_reflectance": base(p),
                              "specular_reflectance": rgb(p.specular),
                              "int_ior": float(p.eta), "ext_ior": 1.0,
                              "nonlinear": bool(p.nonlinear)}, "both"))
    parts: list[tuple[float, dict, bool]] = []
    biased = False
    if opaque:
        tree, biased = _blend(opaque, plugins)
        kinds = {d for *_, d in opaque}
        all_delta = "both" if "both" in kinds else kinds == {True}
        parts.append((sum(w for w, *_ in opaque),
                      tree if s.one_sided else {"type": "twosided", "bsdf": tree},
                      all_delta))
    if kt > 0.0:
        parts.append((kt, {"type": "dielectric", "int_ior": float(s.ior),
                           "ext_ior": float(background_ior)}, True))
    if s.kq > 0.0 and s.rough_dielectric is not None:
        q = s.rough_dielectric
        parts.append((s.kq, {"type": "roughdielectric", "distribution": q.distribution,
                             **_alphas(q, maps("rough_dielectric"), images, uv_map),
                             "int_ior": float(q.eta),
                             "ext_ior": 1.0, "sample_visible": bool(q.sample_visible)},
                      False))
    # A thin dielectric of index 1 reflects nothing: Mitsuba's mask (written by ``path``,
    # whose null interactions are delta bounces, as rtref's thin one) is that exactly,
    # where a blendbsdf with a smooth lobe is not (its delta weighting, above).
    see_through = s.kh if s.kh > 0.0 and s.thin_eta == 1.0 else 0.0
    if s.kh > 0.0 and not see_through:
        parts.append((s.kh, {"type": "thindielectric", "int_ior": float(s.thin_eta),
                             "ext_ior": 1.0}, True))
    if not parts:  # every weight zero cannot happen (k_d = 1 - the others); be safe
        parts.append((1.0, {"type": "twosided", "bsdf": {
            "type": "diffuse", "reflectance": rgb((0, 0, 0))}}, False))
    # A twosided blend of smooth and delta lobes counts as smooth here; mixing it with
    # the dielectric is what matters.
    bsdf, outer_biased = _blend(parts, plugins)
    if biased or outer_biased:
        _delta_weight_note(s, background_ior, notes, where)
    if see_through:
        bsdf = {"type": "mask", "opacity": float(1.0 - see_through), "bsdf": bsdf}
    return _bump_of(s, bsdf, images, uv_map)


def _bump_of(s: Surface, bsdf: dict, images: Images, uv_map) -> dict:
    """``bsdf`` inside the surface's bump or normal map, if it has one."""
    if isinstance(s.bumpmap, NormalMap):
        return {"type": "normalmap", "use_shadowing_function": False,
                "normalmap": bitmap(s.bumpmap, images, uv_map), "bsdf": bsdf}
    if s.bumpmap is not None:
        return _bump(s.bumpmap, bsdf, images, uv_map)
    return bsdf


def _mix(s: Surface, background_ior: float, notes: Notes, where: str, images: Images,
         uv_map, plugins: bool) -> dict:
    """A textured mixture weight (rtref.scene.textured.TexturedMix): ``blendbsdf`` of its
    two ends with the weight's grey ``bitmap``, or ``mask`` where the first end is
    straight through (a thin dielectric of index 1 only). A blendbsdf whose ends mix
    delta and smooth lobes has Mitsuba's bias (module docstring), reported as for a
    constant weight (``rtref_blend`` takes constant weights only)."""
    weight = bitmap(s.mix.weight, images, uv_map, grey=True)
    at0, at1 = s.mix.at0, s.mix.at1
    b0, b1 = (surface_bsdf(replace(e, bumpmap=None), background_ior, notes, where, images,
                           uv_map, plugins) for e in (at0, at1))
    if at0.kh == 1.0 and at0.thin_eta == 1.0:
        return {"type": "mask", "opacity": weight, "bsdf": b1}
    if s.delta:
        _delta_weight_note(s, background_ior, notes, where)
    return {"type": "blendbsdf", "weight": weight, "bsdf_0": b0, "bsdf_1": b1}


def _bump(bump: BumpMap, nested: dict, images: Images, uv_map) -> dict:
    """``bumpmap`` with ``scale = height`` (rtref.materials.bump), without Mitsuba's
    shadowing term, which the scene format does not have."""
    return {"type": "bumpmap", "scale": float(bump.height),
            "use_shadowing_function": False,
            "height": bitmap(bump, images, uv_map, grey=True), "bsdf": nested}
