"""A surface's appearance in the scene description: the mixture of lobes
(:class:`Surface`, with Mitsuba's lobes from :mod:`rtref.scene.mitsuba_materials`) and
the images placed on it (:class:`ImageMap`, the bump and normal maps; a spot light
projects an :class:`ImageMap` too). Plain Python data, like the rest of the description
(:mod:`rtref.scene.description`); the lobes themselves are :mod:`rtref.materials`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rtref.scene.location import Location
from rtref.scene.mitsuba_materials import (
    Conductor,
    Plastic,
    RoughConductor,
    RoughDielectric,
    RoughPlastic,
    Vec3,
)

__all__ = ["BumpMap", "ImageMap", "NormalMap", "Surface"]


@dataclass
class ImageMap:
    """An image placed on a surface's UV: ``(s, t) = (u sx + ox, v sy + oy)``, repeated.

    ``pixels`` is linear RGB, float32, shape (H, W, 3), row 0 the image's *top* row
    (t = 0 is the bottom row, so lookups flip). Loaded when the scene is read, so that a
    missing or broken file is reported with the element's location.

    ``filter``: ``"bilinear"`` (the scene format's) or ``"nearest"`` (the texel that
    contains the point; what Mitsuba's ``bitmap`` with ``filter_type="nearest"`` and its
    ``checkerboard`` read into; rtref's own XML has no attribute for it).
    """

    file: Path
    pixels: np.ndarray
    scale: tuple[float, float] = (1.0, 1.0)
    offset: tuple[float, float] = (0.0, 0.0)
    location: Location = field(default_factory=Location)
    filter: str = "bilinear"


@dataclass
class BumpMap(ImageMap):
    """A grey-scale height field: height ``h = height * g`` along the normal, g in [0, 1]."""

    height: float = 1.0


@dataclass
class NormalMap(ImageMap):
    """Shading normals from an RGB image, Mitsuba's ``normalmap``: ``2 rgb - 1`` in the
    hit's shading frame (:func:`rtref.materials.bump.normal_map_normal`). Not in the
    scene format (the Mitsuba reader makes it); kept in :attr:`Surface.bumpmap`, the one
    perturbation of the shading normal a surface has."""


@dataclass
class Surface:
    """The surface mixture ``k_d C/pi + k_s Phong_n + k_r Mirror + k_t Dielectric(eta)``.

    ``k_d = 1 - k_s - k_r - k_t``; the reader has already rescaled the three weights if
    they summed to more than one (and warned). The fields are named for the formula's
    symbols, as the device's material rows (:class:`rtref.materials.surface.Material`)
    are; the scene file and the differentiable parameters use the scene format's names:

    ====================  ============  ================================================
    ``<surface>``         field         device row
    ====================  ============  ================================================
    ``color``             ``color``     ``color`` (C)
    ``specularamount``    ``ks``        ``ks``; ``kd`` = 1 - ks - kr - kt
    ``specularexp``       ``exponent``  ``exponent`` (n)
    ``reflection``        ``kr``        ``kr``
    ``refractionamount``  ``kt``        ``kt``
    ``refraction``        ``ior``       ``eta`` = ior / ``<background refraction>``
    ====================  ============  ================================================

    Mitsuba's smooth BSDFs that have no scene-format syntax (they come from Mitsuba
    files and Python): ``conductor`` tints the mirror lobe with a conductor's Fresnel
    reflectance; ``kp`` weighs a ``plastic`` lobe; ``kh`` a thin dielectric sheet of
    relative index ``thin_eta``, which reflects ``R' = 2R / (1 + R)`` (R: Fresnel at
    the sheet's angle; the slab's internal reflections summed) and passes ``1 - R'``
    straight through; ``kg`` a ``roughconductor`` lobe (``rough``); ``kq`` a
    ``roughdielectric`` lobe (``rough_dielectric``); ``kc`` a ``roughplastic`` lobe
    (``rough_plastic``). Then ``k_d = 1 - k_s - k_r - k_t - k_p - k_h - k_g - k_q - k_c``.
    """

    color: Vec3 = (0.8, 0.8, 0.8)
    kr: float = 0.0  # k_r, perfect mirror
    kt: float = 0.0  # k_t, smooth dielectric
    ior: float = 1.5
    ks: float = 0.0  # k_s, normalised modified Phong
    exponent: float = 20.0  # Phong exponent n
    # "schlick" (extension): the diffuse lobe k_d C/pi becomes k_d times Schlick's 1994
    # BRDF with specular colour C and this roughness (rtref.materials.schlick).
    model: str = "mixture"
    roughness: float = 0.5
    texture: ImageMap | None = None
    bumpmap: BumpMap | NormalMap | None = None
    emission: Vec3 | None = None  # emitted radiance (area light), extension
    location: Location = field(default_factory=Location)
    conductor: Conductor | None = None  # None: the mirror lobe is white and perfect
    kp: float = 0.0  # k_p, Mitsuba's smooth plastic
    plastic: Plastic | None = None
    kh: float = 0.0  # k_h, Mitsuba's thin dielectric
    thin_eta: float = 1.5
    kg: float = 0.0  # k_g, Mitsuba's rough conductor
    rough: RoughConductor | None = None
    kq: float = 0.0  # k_q, Mitsuba's rough dielectric
    rough_dielectric: RoughDielectric | None = None
    kc: float = 0.0  # k_c, Mitsuba's rough plastic
    rough_plastic: RoughPlastic | None = None
    # Values textures set at each hit (rtref.scene.textured, which imports this module):
    # the weights of a textured blend or mask (a TexturedMix), and textured lobe
    # parameters (ParamMaps).
    mix: object | None = None
    param_maps: tuple = ()
    # Mitsuba's opaque BSDFs outside a ``twosided``: the opaque lobes (k_d, k_s, k_r,
    # k_p, k_g, k_c) are black where the side toward the viewer is the back, the side
    # the normal does not point to (rtref.materials.shading). The scene format's
    # surfaces are two-sided.
    one_sided: bool = False

    @property
    def delta(self) -> bool:
        """Whether a delta lobe is in the mixture: a mirror, a dielectric, a plastic's
        coat, or a thin dielectric other than a mask's straight-through one."""
        return (self.kr > 0 or self.kt > 0 or self.kp > 0
                or (self.kh > 0 and self.thin_eta != 1.0))

    @property
    def kd(self) -> float:
        """k_d = 1 - k_s - k_r - k_t - k_p - k_h - k_g - k_q - k_c."""
        return max(0.0, 1.0 - self.ks - self.kr - self.kt - self.kp - self.kh - self.kg
                   - self.kq - self.kc)
