"""Values a texture sets at each hit, beside a surface's colour: Mitsuba's textured
``blendbsdf`` weight and ``mask`` opacity (:class:`TexturedMix`) and its textured
microfacet roughness (:class:`ParamMap`). Plain Python data, like the rest of the
description (rtref.scene.description); the device side is rtref.materials.shading.

Each is a grey value ``g`` (:class:`GreyMap`): the Rec. 709 luminance of the image's
bilinear (or nearest) RGB, what Mitsuba's ``eval_1`` returns for a 3-channel bitmap, and
the value itself for a grey one.
"""

from __future__ import annotations

from dataclasses import dataclass

from rtref.scene.surface import ImageMap, Surface

__all__ = ["GreyMap", "ParamMap", "TexturedMix"]


@dataclass
class GreyMap(ImageMap):
    """An image read as one grey value per point (module docstring)."""


@dataclass
class TexturedMix:
    """A surface that is ``(1 - w) at0 + w at1`` with ``w`` the grey value of ``weight``
    at the hit, clipped to [0, 1] (Mitsuba's ``blendbsdf``; a ``mask`` of opacity ``w``
    has ``at0`` a thin dielectric of index 1, straight through). Every lobe weight of the
    surface, ``k = k0 + w (k1 - k0)``, and the diffuse lobe's ``k_d C``, are set at each
    hit; the two ends share every lobe's other parameters (the reader refuses the rest),
    which the surface holding this mix has too, its weights those at the mean ``w``."""

    weight: GreyMap
    at0: Surface
    at1: Surface


@dataclass
class ParamMap:
    """A lobe's parameter read from ``map`` at each hit: ``lobe`` ``"rough"`` (the rough
    conductor) or ``"rough_dielectric"``, ``name`` ``"alpha"`` (Mitsuba's textured
    ``alpha`` or ``alpha_u``) or ``"alpha_v"``; Mitsuba clamps them to 1e-4 from below, as
    rtref's lobes do."""

    lobe: str
    name: str
    map: GreyMap
