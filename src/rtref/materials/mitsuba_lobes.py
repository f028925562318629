"""Mitsuba's smooth ``conductor``, ``plastic`` and ``thindielectric`` as lobes of rtref's
mixture (the formulas of Mitsuba 3's ``fresnel.h``, ``conductor.cpp``, ``plastic.cpp`` and
``thindielectric.cpp``; the lobes' sampling is :mod:`rtref.materials.bsdf`).

- Conductor: the mirror lobe ``k_r`` reflects ``specular * F_c(cos theta_i, eta + i k)``
  per channel, ``F_c`` the unpolarised reflectance of a conductor (Moeller's "Optics",
  as Mitsuba's ``fresnel_conductor``). A plain mirror in a scene with conductors is
  ``eta = 0``, ``k = 1``, for which ``F_c = 1`` exactly (``a = 0``, so ``r_s = r_p = 1``).
- Plastic ``k_p``: a delta reflection ``specular F(cos theta_i)`` (the coat's dielectric
  Fresnel) and a smooth lobe ``D (1 - F_i) (1 - F_o) cos theta_o / pi``, where the
  constant ``D = diffuse / (1 - Fdr) / eta^2`` (``1 - diffuse Fdr`` where ``nonlinear``)
  is computed here once per material (:func:`plastic_diffuse`), ``Fdr`` Mitsuba's fit
  of the diffuse Fresnel reflectance of the interior side; for a textured ``diffuse``
  (known at the hit only) the shading step computes ``D`` per hit from the texture's
  value, as Mitsuba does (:func:`diffuse_terms`). rtref samples the lobe's
  delta part with Mitsuba's ``specular_sampling_weight`` ``w`` as a fixed share of
  ``k_p`` (Mitsuba scales it by ``F_i`` per direction, which only lowers the variance):
  the mixture's smooth lobes must keep a share that does not depend on the direction.
- Thin dielectric ``k_h``: reflection ``R' = 2 R / (1 + R)`` (``R + (1 - R)^2 R /
  (1 - R^2)``), ``R`` the Fresnel reflectance at ``|cos theta_i|``, and ``1 - R'``
  straight through (``wo = -wi``, no change of medium).
"""

from __future__ import annotations

import numpy as np

from rtref.core.backend import Color3f, Float, dr
from rtref.materials.surface import fresnel_dielectric

# Device rows of a material without the lobe (gathered only where the scene has it).
PERFECT_MIRROR = {"tint": (1.0, 1.0, 1.0), "cond_eta": (0.0, 0.0, 0.0),
                  "cond_k": (1.0, 1.0, 1.0)}


def fresnel_conductor(cos_i: Float, eta: Color3f, k: Color3f) -> Color3f:
    """Unpolarised reflectance of a conductor of complex index ``eta + i k`` (relative to
    the outside) for light arriving at ``cos_i >= 0`` from outside, per channel."""
    c2 = cos_i * cos_i
    s2 = 1.0 - c2
    s4 = s2 * s2
    t1 = eta * eta - k * k - s2
    a2b2 = dr.safe_sqrt(t1 * t1 + 4.0 * k * k * eta * eta)
    a = dr.safe_sqrt(0.5 * (a2b2 + t1))
    term1 = a2b2 + c2
    term2 = 2.0 * cos_i * a
    r_s = (term1 - term2) / (term1 + term2)
    term3 = a2b2 * c2 + s4
    term4 = term2 * s2
    r_p = r_s * (term3 - term4) / (term3 + term4)
    return 0.5 * (r_s + r_p)


def thin_reflectance(cos_i: Float, eta: Float) -> Float:
    """``R' = 2 R / (1 + R)``: a thin slab's reflectance, its internal reflections summed."""
    R = fresnel_dielectric(dr.abs(cos_i), eta)[0]
    return R * 2.0 / (1.0 + R)


# ---- Host side: per-material constants ----

def fresnel_diffuse_reflectance(eta: float) -> float:
    """Mitsuba's ``fresnel_diffuse_reflectance``: fits of the hemispherically averaged
    Fresnel reflectance, Egan and Hilgeman's (1973) below 1, d'Eon and Irving's (2011)
    above (in float64; Mitsuba evaluates them in float32)."""
    if eta < 1.0:
        return -1.4399 * eta * eta + 0.7099 * eta + 0.6681 + 0.0636 / eta
    i = 1.0 / eta
    return (0.919317 - 3.4793 * i + 6.75335 * i ** 2 - 7.80989 * i ** 3
            + 4.98554 * i ** 4 - 1.36881 * i ** 5)


def plastic_diffuse(diffuse, eta: float, nonlinear: bool) -> np.ndarray:
    """``D = diffuse / (1 - Fdr (diffuse if nonlinear else 1)) / eta^2`` (module
    docstring), ``Fdr`` of the coat's interior side (``1 / eta``)."""
    d = np.asarray(diffuse, np.float64)
    fdr = fresnel_diffuse_reflectance(1.0 / eta)
    return d / (1.0 - (d * fdr if nonlinear else fdr)) / (eta * eta)


def diffuse_terms(fdr: float, eta: float, nonlinear: bool) -> tuple[float, float, float]:
    """``(a, b, c)`` of ``D = d c / (1 - (a d + b))`` for a base colour ``d`` known at the
    hit only (a textured base, rtref.materials.shading): ``a = Fdr`` and ``b = 0`` where
    ``nonlinear``, else ``a = 0`` and ``b = Fdr``; ``c = 1 / eta^2``. ``Fdr`` is the
    internal reflectance (a rough plastic's too)."""
    return (fdr, 0.0, 1.0 / (eta * eta)) if nonlinear else (0.0, fdr, 1.0 / (eta * eta))


def plastic_terms(p) -> tuple[float, float, float]:
    """:func:`diffuse_terms` of a smooth plastic (rtref.scene.mitsuba_materials.Plastic)."""
    return diffuse_terms(fresnel_diffuse_reflectance(1.0 / p.eta), p.eta, p.nonlinear)


def rows(surfaces) -> dict[str, list]:
    """The device rows of the Mitsuba lobes for ``surfaces`` (rtref.scene.description):
    ``name -> one value (float or RGB triple) per surface``."""
    out: dict[str, list] = {name: [] for name in (
        "tint", "cond_eta", "cond_k", "kp", "p_diffuse", "p_specular", "p_eta", "p_w", "kh",
        "h_eta")}
    for s in surfaces:
        c, p = s.conductor, s.plastic
        out["tint"].append(tuple(c.specular) if c else PERFECT_MIRROR["tint"])
        out["cond_eta"].append(tuple(c.eta) if c else PERFECT_MIRROR["cond_eta"])
        out["cond_k"].append(tuple(c.k) if c else PERFECT_MIRROR["cond_k"])
        on = p is not None and s.kp > 0
        out["kp"].append(s.kp if on else 0.0)
        # A textured base is set at each hit (rtref.materials.shading); zero here, so
        # that a path that skipped the shading step would show black.
        out["p_diffuse"].append(tuple(plastic_diffuse(p.diffuse, p.eta, p.nonlinear))
                                if on and not p.textured else (0.0, 0.0, 0.0))
        out["p_specular"].append(tuple(p.specular) if on else (0.0, 0.0, 0.0))
        out["p_eta"].append(p.eta if on else 1.5)
        out["p_w"].append(p.sampling_weight if on else 0.5)
        out["kh"].append(s.kh)
        out["h_eta"].append(s.thin_eta)
    return out
