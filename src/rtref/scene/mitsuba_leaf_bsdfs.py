"""Pass 2 of the Mitsuba reader, the leaves of a BSDF tree: ``diffuse``, ``conductor``,
``roughconductor``, ``plastic``, ``roughplastic``, ``thindielectric``, ``dielectric`` and
``roughdielectric``, each as one lobe of rtref's surface mixture (:class:`Lobes`, weight
1). How the tree mixes them (``blendbsdf``, ``mask``, ``twosided``) is
:mod:`rtref.scene.mitsuba_bsdfs`; textures are :mod:`rtref.scene.mitsuba_textures`
(:class:`TextureMapping`, which this extends).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rtref.io.srgb import LUMINANCE
from rtref.scene.mitsuba_materials import (
    Conductor,
    Plastic,
    RoughConductor,
    RoughDielectric,
    RoughPlastic,
)
from rtref.scene.mitsuba_textures import TextureMapping
from rtref.scene.mitsuba_values import rgb
from rtref.scene.surface import ImageMap
from rtref.scene.textured import GreyMap, ParamMap

__all__ = ["LeafBsdfMapping", "Lobes", "grey_mean"]


@dataclass
class Lobes:
    """A BSDF as rtref's mixture: weights, ``kd C`` summed, and where sides differ."""

    kd: float = 0.0
    kd_color: np.ndarray = field(default_factory=lambda: np.zeros(3))
    kr: float = 0.0
    kt: float = 0.0
    ior: float | None = None
    one_sided: bool = False  # an opaque lobe that Mitsuba shades from the front only
    texture: ImageMap | None = None  # replaces C of the diffuse lobe (weight kd)
    conductor: Conductor | None = None  # the mirror lobe's Fresnel and tint
    kp: float = 0.0
    plastic: Plastic | None = None
    kh: float = 0.0
    thin_eta: float | None = None
    kg: float = 0.0
    rough: RoughConductor | None = None
    kq: float = 0.0
    rough_dielectric: RoughDielectric | None = None
    kc: float = 0.0
    rough_plastic: RoughPlastic | None = None
    # A textured weight (rtref.scene.textured.TexturedMix): (weight, at w = 0, at w = 1);
    # the fields above are then the mixture at the weight's mean.
    mix: tuple[GreyMap, Lobes, Lobes] | None = None
    maps: tuple[ParamMap, ...] = ()  # textured lobe parameters
    two_sided: bool = False  # an opaque lobe inside a ``twosided``

    def scaled(self, w: float) -> Lobes:
        on = w > 0
        return Lobes(w * self.kd, w * self.kd_color, w * self.kr, w * self.kt, self.ior,
                     self.one_sided and on, self.texture if on else None,
                     self.conductor if on else None, w * self.kp,
                     self.plastic if on else None, w * self.kh,
                     self.thin_eta if on else None, w * self.kg,
                     self.rough if on else None, w * self.kq,
                     self.rough_dielectric if on else None, w * self.kc,
                     self.rough_plastic if on else None,
                     (self.mix[0], self.mix[1].scaled(w), self.mix[2].scaled(w))
                     if on and self.mix else None, self.maps if on else (),
                     self.two_sided and on)


class LeafBsdfMapping(TextureMapping):
    """The leaf BSDFs of :class:`rtref.scene.mitsuba_bsdfs.BsdfMapping`. Each method maps
    node ``i`` to its lobe, or returns None after recording why rtref has none;
    ``value(key, default)`` reads the node's parameter ``key`` from ``params`` (the top
    BSDF's traverse) under ``prefix``; ``twosided``: the node is inside a ``twosided``."""

    def diffuse(self, i: int | None, value, params, prefix: str,
                twosided: bool) -> Lobes | None:
        """``diffuse`` as the lobe ``k_d`` of constant or textured reflectance."""
        if self.is_image(self.nodes.named(i, "reflectance")):
            tex = self.bitmap(self.nodes.named(i, "reflectance"), params,
                              prefix + "reflectance.", ImageMap)
            return None if tex is None else Lobes(kd=1.0, kd_color=np.ones(3),
                                                  one_sided=not twosided, texture=tex,
                                                  two_sided=twosided)
        c = rgb(value("reflectance.value"))
        if c is None or c.size != 3 or not np.all(np.isfinite(c)) or np.any(c < 0) \
                or np.any(c > 1):
            self.problem(i, f"'reflectance': found {c}, expected an RGB colour with "
                            "each channel in [0, 1]")
            return None
        lit = bool(np.any(c > 0))  # black is black from either side
        return Lobes(kd=1.0, kd_color=c, one_sided=not twosided and lit,
                     two_sided=twosided and lit)

    def conductor(self, i: int, value, params, prefix: str,
                  twosided: bool) -> Lobes | None:
        """``conductor`` as the mirror lobe ``k_r``, tinted by its Fresnel unless it is a
        perfect mirror."""
        # eta and k as the instantiated object holds them (a named material's
        # values in this RGB variant), not from a table of rtref's.
        eta, k, r = (rgb(value(key + ".value")) for key in (
            "eta", "k", "specular_reflectance"))
        bad = _conductor_problems(eta, k, r)
        if bad:
            self.problem(i, "; ".join(bad) + " (constants: rtref's conductor is not "
                            "textured)")
            return None
        if np.all(eta == 0) and np.all(k == 1) and np.all(r == 1):
            # a perfect mirror
            return Lobes(kr=1.0, one_sided=not twosided, two_sided=twosided)
        return Lobes(kr=1.0, one_sided=not twosided, two_sided=twosided, conductor=Conductor(
            tuple(map(float, eta)), tuple(map(float, k)), tuple(map(float, r))))

    def plastic(self, i: int, value, params, prefix: str,
                twosided: bool) -> Lobes | None:
        """``plastic`` as the lobe ``k_p`` (rtref.materials.mitsuba_lobes), of constant or
        textured diffuse_reflectance."""
        eta = value("eta")
        d, r, tex, bad = self._base(i, value, params, prefix, "plastic")
        if eta is None or not eta[0] > 0 or eta[0] == 1:
            bad.append(f"'eta' {eta}: expected a relative index > 0 and not 1")
        for b in bad:
            self.problem(i, b)
        if bad:
            return None
        nonlinear = bool(self.nodes.props[i].get("nonlinear", False))
        return Lobes(kp=1.0, one_sided=not twosided, two_sided=twosided, texture=tex,
                     plastic=Plastic(
            d, r, float(eta[0]), nonlinear, textured=tex is not None))

    def thin_dielectric(self, i: int, value, params, prefix: str,
                        twosided: bool) -> Lobes | None:
        """``thindielectric`` as the lobe ``k_h``, untinted."""
        eta = value("eta")
        tinted = [key for key in ("specular_reflectance", "specular_transmittance")
                  if any(k.startswith(prefix + key) for k in params.keys())]
        if tinted or eta is None or not eta[0] > 0:
            self.problem(i, f"{', '.join(tinted) or f'eta {eta}'}: rtref's thin "
                            "dielectric is untinted (specular_reflectance and "
                            "_transmittance 1), of a relative index > 0")
            return None
        return Lobes(kh=1.0, thin_eta=float(eta[0]))

    def dielectric(self, i: int, value, params, prefix: str,
                   twosided: bool) -> Lobes | None:
        """``dielectric`` as the lobe ``k_t``: a plain interface, never in a ``twosided``."""
        eta = value("eta")
        bad = [key for key in ("specular_reflectance", "specular_transmittance")
               if (v := value(key + ".value")) is not None and np.any(v != 1)]
        if bad or twosided or eta is None or not eta[0] > 0:
            self.problem(i, f"{', '.join(bad) or 'twosided'}: rtref's dielectric is a "
                            "plain interface (specular_reflectance and _transmittance "
                            "1), never two-sided")
            return None
        return Lobes(kt=1.0, ior=float(eta[0]))

    def _microfacets(self, i: int, value, params, prefix: str, lobe: str):
        """The alpha (``alpha_u``), ``alpha_v`` (None where isotropic) and the
        distribution of a rough BSDF node, each alpha a constant > 0 or a bitmap or
        checkerboard (its grey value at each hit: a :class:`ParamMap` of ``lobe``, the
        lobe's alpha then the texels' mean), and what is wrong with them."""
        props = self.nodes.props[i]
        bad, maps = [], []

        def one(name: str, field: str) -> float | None:
            t = self.nodes.named(i, name)
            if self.is_image(t):
                g = self.grey(t, params, f"{prefix}{name}.")
                if g is None:  # the texture's own problems are recorded too
                    bad.append(f"'{name}': an unusable texture")
                    return None
                maps.append(ParamMap(lobe, field, g))
                return grey_mean(g)
            a = value(name + ".value")
            if a is None or a.size != 1 or not np.isfinite(a[0]) or not a[0] > 0:
                bad.append(f"'{name}': found {a}, expected a constant > 0, a bitmap or a "
                           "checkerboard")
                return None
            return float(a[0])

        alpha_v = None
        if any(k.startswith((prefix + "alpha_u.", prefix + "alpha_v.")) for k in params.keys()):
            alpha, av = one("alpha_u", "alpha"), one("alpha_v", "alpha_v")
            if alpha is not None and av is not None and (av != alpha or maps):
                alpha_v = av  # a textured alpha_v is a row of its own
        else:
            alpha = one("alpha", "alpha")
        dist = str(props.get("distribution", "beckmann"))
        if dist not in ("ggx", "beckmann"):
            bad.append(f"'distribution' {dist}: expected 'ggx' or 'beckmann'")
        return (alpha if not bad else None), alpha_v, dist, bad, tuple(maps)

    def rough_dielectric(self, i: int, value, params, prefix: str,
                         twosided: bool) -> Lobes | None:
        """``roughdielectric`` as the lobe ``k_q`` (rtref.materials.rough_dielectric):
        of alpha (or alpha_u, alpha_v) constant or textured, untinted (Mitsuba's
        ``twosided`` refuses it)."""
        alpha, alpha_v, dist, bad, maps = self._microfacets(
            i, value, params, prefix, "rough_dielectric")
        visible = bool(self.nodes.props[i].get("sample_visible", True))
        if alpha_v is not None and not visible:
            bad.append("'sample_visible' false with 'alpha_u' != 'alpha_v': rtref's "
                       "anisotropic rough dielectric samples visible normals only "
                       "(expected sample_visible true)")
        eta = value("eta")
        bad += [f"'{key}': rtref's rough dielectric is untinted (expected 1)"
                for key in ("specular_reflectance", "specular_transmittance")
                if any(k.startswith(prefix + key) for k in params.keys())
                and not np.all(value(key + ".value", np.zeros(1)) == 1)]
        if eta is None or eta.size != 1 or not eta[0] > 0 or eta[0] == 1:
            bad.append(f"'int_ior' / 'ext_ior' {eta}: expected a relative index > 0, not 1")
        if bad:
            self.problem(i, "; ".join(bad))
            return None
        return Lobes(kq=1.0, rough_dielectric=RoughDielectric(alpha, dist, float(eta[0]),
                                                              visible, alpha_v), maps=maps)

    def rough_plastic(self, i: int, value, params, prefix: str,
                      twosided: bool) -> Lobes | None:
        """``roughplastic`` as the lobe ``k_c`` (rtref.materials.rough_plastic), of
        constant diffuse_reflectance and specular_reflectance (Mitsuba's alpha is a
        constant, isotropic: it refuses the rest itself)."""
        props = self.nodes.props[i]
        alpha, eta, bad = value("alpha"), value("eta"), []
        dist = str(props.get("distribution", "beckmann"))
        if dist not in ("ggx", "beckmann"):
            bad.append(f"'distribution' {dist}: expected 'ggx' or 'beckmann'")
        d, r, tex, more = self._base(i, value, params, prefix, "rough plastic")
        bad += more
        if eta is None or eta.size != 1 or not eta[0] > 0 or eta[0] == 1:
            bad.append(f"'eta' {eta}: expected a relative index > 0 and not 1")
        if bad:
            self.problem(i, "; ".join(bad))
            return None
        return Lobes(kc=1.0, one_sided=not twosided, two_sided=twosided, texture=tex,
                     rough_plastic=RoughPlastic(
            d, r, float(eta[0]), bool(props.get("nonlinear", False)), float(alpha[0]), dist,
            bool(props.get("sample_visible", True)), textured=tex is not None))

    def _base(self, i: int, value, params, prefix: str, what: str):
        """A plastic's ``diffuse_reflectance`` (a constant, or a bitmap or checkerboard
        texture with the texels' mean, which sets Mitsuba's sampling share only), its
        ``specular_reflectance``, the texture or None, and what is wrong with them."""
        tex, d = None, rgb(value("diffuse_reflectance.value"))
        t = self.nodes.named(i, "diffuse_reflectance")
        if self.is_image(t):
            tex = self.bitmap(t, params, prefix + "diffuse_reflectance.", ImageMap)
            if tex is None:  # its problems are recorded
                return None, None, None, ["'diffuse_reflectance': an unusable texture"]
            d = np.asarray(tex.pixels, np.float64).reshape(-1, 3).mean(axis=0)
        # absent: Mitsuba's 1; a texture has parameters but no single value
        textured = any(k.startswith(prefix + "specular_reflectance.") for k in params.keys())
        r = rgb(value("specular_reflectance.value", None if textured else np.ones(1)))
        bad = [f"'{key}': found {v}, expected an RGB colour in [0, 1] (or, for "
               f"diffuse_reflectance, a bitmap or checkerboard: rtref's {what}'s "
               "coat is not textured)" for key, v in (
                   ("diffuse_reflectance", d), ("specular_reflectance", r))
               if v is None or v.size != 3 or not np.all(np.isfinite(v))
               or np.any(v < 0) or np.any(v > 1)]
        if bad:
            return None, None, tex, bad
        return tuple(map(float, d)), tuple(map(float, r)), tex, bad

    def rough_conductor(self, i: int, value, params, prefix: str,
                        twosided: bool) -> Lobes | None:
        """``roughconductor`` as the lobe ``k_g`` (rtref.materials.microfacet):
        of alpha (or alpha_u, alpha_v) constant or textured, of constant eta, k and
        specular_reflectance."""
        alpha, alpha_v, dist, bad, maps = self._microfacets(
            i, value, params, prefix, "rough")
        eta, k, r = (rgb(value(key + ".value", np.ones(1) if key[0] == "s" else None))
                     for key in ("eta", "k", "specular_reflectance"))
        bad += _conductor_problems(eta, k, r)
        if bad:
            self.problem(i, "; ".join(bad) + " (eta, k and specular_reflectance: constants "
                            "in rtref's rough conductor)")
            return None
        return Lobes(kg=1.0, one_sided=not twosided, two_sided=twosided, rough=RoughConductor(
            alpha, dist, tuple(map(float, eta)), tuple(map(float, k)),
            tuple(map(float, r)), alpha_v), maps=maps)


def grey_mean(g: GreyMap) -> float:
    """The mean grey value of ``g``'s texels (rtref.scene.textured)."""
    px = np.asarray(g.pixels, np.float64)
    return float(px.mean() if px.shape[-1] == 1 else (px.reshape(-1, 3) @ LUMINANCE).mean())


def _conductor_problems(eta, k, r) -> list[str]:
    """What is wrong with a conductor's constant ``eta``, ``k`` and
    ``specular_reflectance`` (RGB each; None where not a constant)."""
    return [f"'{key}': found {v}, expected {want}" for key, v, want in (
        ("eta", eta, "an RGB value >= 0"), ("k", k, "an RGB value >= 0"),
        ("specular_reflectance", r, "an RGB colour in [0, 1]"))
        if v is None or v.size != 3 or not np.all(np.isfinite(v)) or np.any(v < 0)
        or (key == "specular_reflectance" and np.any(v > 1))]
