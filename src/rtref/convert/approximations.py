"""rtref's lobes that Mitsuba 3 has no plugin for, Phong and Schlick, as the nearest
built-in microfacet lobes, and the errors measured for them (each use is reported as
approximate). The converter's surfaces are :mod:`rtref.convert.materials`.

Phong. Mitsuba 3 has no Phong BSDF. The nearest built-in lobe is a white microfacet
mirror, ``roughconductor`` with reflectance 1. At normal incidence the modified Phong
lobe ``(n+2)/(2 pi) cos^n(alpha)`` about the mirror direction is close to Gaussian in the
half-vector angle with variance ``1 / (4 (n + 2))`` (``alpha = 2 theta_h``), which is
Beckmann's with ``alpha_b^2 = 1 / (2 (n + 2))``; a least-squares fit confirms it (the
fitted alpha is within 3% of the formula for n = 10 .. 100). Measured difference of
``f cos theta_o`` integrated over the hemisphere (L1, tests/test_converter.py): below 1%
of the lobe at normal incidence for n >= 10. It grows with the angle of incidence,
because the normalised Phong lobe's albedo falls as ``cos theta_i`` (its lobe is cut by
the horizon and keeps its normalisation) while the microfacet lobe's stays near 1: the
highlight of the converted scene is too bright by about ``1/cos theta_i`` (15% at 30
degrees, 2x at 60 degrees). No Mitsuba 3 plugin reproduces that falloff, so every
surface with ``specularamount > 0`` is reported as approximate, unless ``plugins=True``
puts rtref's own lobe in a Python BSDF (``rtref_phong``).

Schlick. Schlick's distribution is GGX with ``alpha^2 = r`` (exact); its masking
``v / (k - k v + v)`` with ``k = sqrt(r) / 2`` is an approximation of Smith's GGX masking,
which Mitsuba uses; its Fresnel ``C + (1 - C)(1 - u)^5`` is Schlick's approximation of a
dielectric's, which is what a conductor with ``k = 0`` and the real index whose
normal-incidence reflectance is C computes exactly. Measured (directional albedo, C in
{0.1, 0.45, 0.9}, r in {0.02, 0.15, 0.6}): within 4% at normal incidence, Mitsuba's
1-9% brighter at 45 degrees and up to 30% brighter at 75 degrees for dark colours
(L1 of the lobes 1-5%, 4-18% and 5-32%); reported as approximate. A textured Schlick
colour cannot become an index of refraction: it goes to ``specular_reflectance`` of a
``material = "none"`` conductor (no Fresnel rise at grazing), also reported.
"""

from __future__ import annotations

import math

from rtref.convert.notes import Notes
from rtref.convert.plugins import rgb
from rtref.scene.surface import Surface

__all__ = ["phong_alpha", "phong_bsdf", "schlick_bsdf", "schlick_eta"]

# Schlick colours at or above this are treated as this (eta would be infinite at C = 1).
SCHLICK_MAX_REFLECTANCE = 0.9999


def phong_alpha(n: float) -> float:
    """Beckmann roughness standing in for the normalised Phong exponent ``n`` (module
    docstring): ``1 / sqrt(2 (n + 2))``."""
    return 1.0 / math.sqrt(2.0 * (max(n, 0.0) + 2.0))


def schlick_eta(color) -> list[float]:
    """Real index of refraction whose normal-incidence Fresnel reflectance is ``color``:
    ``F0 = ((eta - 1) / (eta + 1))^2``, so ``eta = (1 + sqrt F0) / (1 - sqrt F0)``."""
    out = []
    for c in color:
        s = math.sqrt(min(max(float(c), 0.0), SCHLICK_MAX_REFLECTANCE))
        out.append((1.0 + s) / (1.0 - s))
    return out


def phong_bsdf(s: Surface, notes: Notes, where: str) -> dict:
    """The white Beckmann ``roughconductor`` standing in for the Phong lobe of ``s``
    (module docstring), reported to ``notes``."""
    a = phong_alpha(s.exponent)
    notes.warn(f"{where}: Phong highlight (specularamount {s.ks:g}, specularexp "
               f"{s.exponent:g}) approximated by a white Beckmann "
               f"roughconductor, alpha {a:.4f}: within 1% at normal incidence, "
               f"brighter by about 1/cos(incidence) at oblique incidence "
               f"(plugins=True: exact rtref_phong)")
    return {"type": "roughconductor", "material": "none", "distribution": "beckmann",
            "alpha": a}


def schlick_bsdf(s: Surface, colour, notes: Notes, where: str) -> dict:
    """The GGX ``roughconductor`` standing in for the Schlick BRDF of ``s`` of colour
    ``colour`` (an RGB value or a ``bitmap``; module docstring), reported to ``notes``."""
    alpha = math.sqrt(max(s.roughness, 1e-8))
    if s.texture is not None:
        notes.warn(f"{where}: Schlick BRDF with a texture: approximated by a GGX "
                   f"roughconductor (alpha {alpha:.4f}) whose reflectance is the texture "
                   f"at every angle (no Fresnel rise toward grazing)")
        return {"type": "roughconductor", "material": "none", "distribution": "ggx",
                "alpha": alpha, "specular_reflectance": colour}
    notes.warn(f"{where}: Schlick BRDF (roughness {s.roughness:g}) approximated by a GGX "
               f"roughconductor (alpha {alpha:.4f}, Smith masking and exact dielectric "
               f"Fresnel in place of Schlick's approximations): albedo within 4% at normal "
               f"incidence, up to 30% brighter at grazing angles")
    return {"type": "roughconductor", "distribution": "ggx", "alpha": alpha,
            "eta": rgb(schlick_eta(s.color)), "k": rgb((0.0, 0.0, 0.0))}
