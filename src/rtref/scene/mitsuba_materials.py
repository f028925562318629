"""Mitsuba's lobes in the scene description: what a :class:`rtref.scene.surface.Surface`
holds for a Mitsuba ``conductor``, ``plastic``, ``roughconductor``, ``roughdielectric`` or
``roughplastic`` (their weights are the surface's ``kr``, ``kp``, ``kg``, ``kq``, ``kc``).
Plain Python data, like the rest of the description; the lobes themselves are
:mod:`rtref.materials`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Vec3 = tuple[float, float, float]

__all__ = ["Conductor", "Plastic", "RoughConductor", "RoughDielectric", "RoughPlastic",
           "Vec3"]


@dataclass
class Conductor:
    """Mitsuba's smooth ``conductor``: the mirror lobe reflects
    ``specular * F_conductor(cos theta_i, eta + i k)`` per RGB channel (Mitsuba's
    ``fresnel_conductor``; ``eta`` 0, ``k`` 1 is a perfect mirror)."""

    eta: Vec3 = (0.0, 0.0, 0.0)
    k: Vec3 = (1.0, 1.0, 1.0)
    specular: Vec3 = (1.0, 1.0, 1.0)


@dataclass
class Plastic:
    """Mitsuba's smooth ``plastic``: a dielectric coat of relative index ``eta``
    (interior / exterior) over a diffuse base. Its lobe ``k_p`` is a delta reflection
    ``specular F(cos theta_i)`` plus the base seen through the coat,
    ``diffuse / (1 - Fdr) (1 - F_i) (1 - F_o) / (pi eta^2)`` with ``Fdr`` Mitsuba's
    ``fresnel_diffuse_reflectance(1 / eta)``, times ``diffuse`` too where ``nonlinear``
    (rtref.materials.mitsuba_lobes)."""

    diffuse: Vec3 = (0.5, 0.5, 0.5)
    specular: Vec3 = (1.0, 1.0, 1.0)
    eta: float = 1.49 / 1.000277
    nonlinear: bool = False
    # The surface's texture is ``diffuse`` at each hit (``diffuse`` then holds the
    # texels' mean, which sets the sampling share only).
    textured: bool = False

    @property
    def sampling_weight(self) -> float:
        """Mitsuba's ``specular_sampling_weight``: the share of the coat's delta
        reflection when the lobe is sampled (it changes no expected value)."""
        s, d = float(np.mean(self.specular)), float(np.mean(self.diffuse))
        return s / (s + d) if s + d > 0 else 0.5


@dataclass
class RoughConductor:
    """Mitsuba's ``roughconductor``: microfacets of roughness ``alpha`` with
    the ``distribution`` ``"ggx"`` or ``"beckmann"``, Smith's separable shadowing and
    masking, and ``specular * F_conductor(wi.h, eta + i k)`` per RGB channel
    (rtref.materials.microfacet). Its lobe ``k_g`` is smooth (glossy). Anisotropic where
    ``alpha_v`` is set: ``alpha`` is then Mitsuba's ``alpha_u`` (along the shading
    frame's tangent, ``dp/du`` made normal to ``n``), ``alpha_v`` across it."""

    alpha: float = 0.1
    distribution: str = "beckmann"
    eta: Vec3 = (0.0, 0.0, 0.0)
    k: Vec3 = (1.0, 1.0, 1.0)
    specular: Vec3 = (1.0, 1.0, 1.0)
    alpha_v: float | None = None


@dataclass
class RoughDielectric:
    """Mitsuba's ``roughdielectric``: an interface of relative index ``eta``
    (``int_ior / ext_ior``) with microfacets of roughness ``alpha`` (``"ggx"`` or
    ``"beckmann"``) that reflect and refract (Walter et al. 2007), its normals sampled
    visible or not (``sample_visible``; rtref.materials.rough_dielectric). Its lobe
    ``k_q`` is smooth (glossy) and one-sided (the side decides the indices). Anisotropic
    where ``alpha_v`` is set, as :class:`RoughConductor` (visible normals only)."""

    alpha: float = 0.1
    distribution: str = "beckmann"
    eta: float = 1.5046 / 1.000277  # Mitsuba's defaults: bk7 in air
    sample_visible: bool = True
    alpha_v: float | None = None


@dataclass
class RoughPlastic:
    """Mitsuba's ``roughplastic``, isotropic: a rough dielectric coat of relative index
    ``eta`` (microfacets of roughness ``alpha``, ``"ggx"`` or ``"beckmann"``) over a
    diffuse base, the coat's transmittance and internal reflectance precomputed as
    Mitsuba does (rtref.materials.rough_plastic). Its lobe ``k_c`` is smooth: the coat
    glossy, the base diffuse."""

    diffuse: Vec3 = (0.5, 0.5, 0.5)
    specular: Vec3 = (1.0, 1.0, 1.0)
    eta: float = 1.49 / 1.000277  # Mitsuba's defaults: polypropylene in air
    nonlinear: bool = False
    alpha: float = 0.1
    distribution: str = "beckmann"
    sample_visible: bool = True
    textured: bool = False  # as Plastic's

    @property
    def sampling_weight(self) -> float:
        """Mitsuba's ``specular_sampling_weight``: the coat's share in sampling, before
        its scaling by the coat's reflectance."""
        s, d = float(np.mean(self.specular)), float(np.mean(self.diffuse))
        return s / (s + d) if s + d > 0 else 0.5
