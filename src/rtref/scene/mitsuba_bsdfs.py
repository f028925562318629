"""Pass 2 of the Mitsuba reader, BSDFs: a Mitsuba BSDF tree to rtref's surface mixture,
``mask`` to a thin dielectric of index 1 in the mix. Textures, bump and normal maps are
:mod:`rtref.scene.mitsuba_textures` (:class:`TextureMapping`, which this extends).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rtref.io.srgb import LUMINANCE
from rtref.scene.description import (
    Conductor,
    ImageMap,
    Plastic,
    RoughConductor,
    RoughDielectric,
    RoughPlastic,
    Surface,
)
from rtref.scene.mitsuba_textures import TextureMapping
from rtref.scene.mitsuba_values import arr, rgb
from rtref.scene.textured import GreyMap, ParamMap, TexturedMix

__all__ = ["BsdfMapping", "Lobes"]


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


class BsdfMapping(TextureMapping):
    """The BSDF half of :class:`rtref.scene.mitsuba_objects.SceneMapper`."""

    def surface(self, bsdf) -> tuple[Surface, Lobes]:
        i = self.nodes.index(bsdf)
        params = self.mi.traverse(bsdf)
        bump, prefix, top = None, "", i
        if i is not None and self.nodes.plugins[i] in ("bumpmap", "normalmap"):
            bump = (self.bump if self.nodes.plugins[i] == "bumpmap" else self.normal_map)(
                i, params)
            kids = self.nodes.kids(i, "BSDF")
            top, prefix = (kids[0] if kids else None), "nested_bsdf."
        lobes = self.lobes(top, params, prefix, False) or Lobes(kd=1.0,
                                                                 kd_color=np.full(3, 0.5))
        s = self._surface_of(lobes, i, bump)
        if lobes.mix is not None:
            weight, at0, at1 = lobes.mix
            s.mix = TexturedMix(weight, self._surface_of(at0, i, None),
                                self._surface_of(at1, i, None))
        delta = (lobes.kr > 0 or lobes.kt > 0 or lobes.kp > 0
                 or (lobes.kh > 0 and lobes.thin_eta != 1.0))  # index 1: a mask's null
        smooth = lobes.kg > 0 or lobes.kq > 0 or lobes.kc > 0 or (lobes.kd > 0 and (
            np.any(np.asarray(s.color) != 1.0) or lobes.texture is not None))
        if delta and smooth:
            self.note(i, "a mirror, dielectric or plastic coat mixed with a smooth lobe "
                         "other than a white diffuse one: Mitsuba 3.8 - 3.9.1's blendbsdf "
                         "weights the delta lobe's sample with the smooth lobe's value, so "
                         "Mitsuba's render is biased there; rtref renders the mixture")
        return s, lobes

    def _surface_of(self, lobes: Lobes, i: int | None, bump) -> Surface:
        color = lobes.kd_color / lobes.kd if lobes.kd > 0 and lobes.texture is None \
            else np.full(3, 0.8)
        return Surface(color=tuple(float(c) for c in np.clip(color, 0.0, 1.0)),
                       kr=lobes.kr, kt=lobes.kt,
                       ior=lobes.ior if lobes.ior is not None else 1.5,
                       texture=lobes.texture, bumpmap=bump, location=self.loc(i),
                       conductor=lobes.conductor, kp=lobes.kp, plastic=lobes.plastic,
                       kh=lobes.kh, thin_eta=lobes.thin_eta or 1.5, kg=lobes.kg,
                       rough=lobes.rough, kq=lobes.kq,
                       rough_dielectric=lobes.rough_dielectric, kc=lobes.kc,
                       rough_plastic=lobes.rough_plastic, param_maps=lobes.maps,
                       one_sided=lobes.one_sided)

    def lobes(self, i: int | None, params, prefix: str, twosided: bool) -> Lobes | None:
        """The mixture of BSDF node ``i`` (None: Mitsuba's default diffuse), values read
        from ``params`` (the top BSDF's traverse) under ``prefix``."""
        plugin = self.nodes.plugins[i] if i is not None else "diffuse"

        def value(key: str, default=None):
            k = prefix + key
            return arr(params[k]) if k in params.keys() else default

        if plugin == "diffuse":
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
        if plugin == "conductor":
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
        if plugin == "roughconductor":
            return self.rough_conductor(i, value, params, prefix, twosided)
        if plugin == "roughdielectric":
            return self.rough_dielectric(i, value, params, prefix, twosided)
        if plugin == "roughplastic":
            return self.rough_plastic(i, value, params, prefix, twosided)
        if plugin == "mask":
            return self.mask(i, value, params, prefix, twosided)
        if plugin == "plastic":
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
        if plugin == "thindielectric":
            eta = value("eta")
            tinted = [key for key in ("specular_reflectance", "specular_transmittance")
                      if any(k.startswith(prefix + key) for k in params.keys())]
            if tinted or eta is None or not eta[0] > 0:
                self.problem(i, f"{', '.join(tinted) or f'eta {eta}'}: rtref's thin "
                                "dielectric is untinted (specular_reflectance and "
                                "_transmittance 1), of a relative index > 0")
                return None
            return Lobes(kh=1.0, thin_eta=float(eta[0]))
        if plugin == "dielectric":
            eta = value("eta")
            bad = [key for key in ("specular_reflectance", "specular_transmittance")
                   if (v := value(key + ".value")) is not None and np.any(v != 1)]
            if bad or twosided or eta is None or not eta[0] > 0:
                self.problem(i, f"{', '.join(bad) or 'twosided'}: rtref's dielectric is a "
                                "plain interface (specular_reflectance and _transmittance "
                                "1), never two-sided")
                return None
            return Lobes(kt=1.0, ior=float(eta[0]))
        if plugin in ("bumpmap", "normalmap"):
            self.problem(i, f"a {plugin} inside another BSDF: rtref's {plugin} perturbs the "
                            f"whole surface (put the {plugin} outermost)")
            return None
        children = self.nodes.kids(i, "BSDF")
        if plugin == "twosided":
            if len(children) != 1:
                self.problem(i, "two different BSDFs for the two sides: rtref's surfaces "
                                "are the same on both")
                return None
            return self.lobes(children[0], params, prefix + "brdf_0.", True)
        # blendbsdf: (1 - w) bsdf_0 + w bsdf_1
        t = self.nodes.named(i, "weight")
        w = value("weight.value")
        if not self.is_image(t) and (w is None or w.size != 1 or not 0.0 <= w[0] <= 1.0):
            self.problem(i, "'weight' must be a constant in [0, 1], a bitmap or a "
                            "checkerboard")
            return None
        a, b = (self.lobes(j, params, f"{prefix}bsdf_{n}.", twosided)
                for n, j in enumerate(children))
        if a is None or b is None:
            return None
        if not self.is_image(t):
            return self._combine(i, a.scaled(1.0 - w[0]), b.scaled(w[0]))
        return self._textured(i, self.grey(t, params, prefix + "weight."), a, b)

    def _textured(self, i: int, weight: GreyMap | None, a: Lobes, b: Lobes) -> Lobes | None:
        """``(1 - w) a + w b`` for the grey texture ``weight`` (None: it was refused):
        the mixture at the mean ``w``, with both ends (rtref.scene.textured)."""
        if weight is None:
            return None
        if a.mix is not None or b.mix is not None:
            self.problem(i, "a textured weight mixed with another textured weight: "
                            "rtref's surface has one")
            return None
        m = _grey_mean(weight)
        out = self._combine(i, a.scaled(1.0 - m), b.scaled(m))
        if out is not None:
            out.mix = (weight, a, b)
        return out

    def _combine(self, i: int, a: Lobes, b: Lobes) -> Lobes | None:
        """The sum of two weighted mixtures (their weights sum to 1), or None after
        recording why rtref's one surface cannot hold both."""
        if a.kt > 0 and b.kt > 0 and a.ior != b.ior:
            self.problem(i, "two dielectrics of different eta: rtref's surface has one")
            return None
        for what, x, y in (("conductors", a.conductor if a.kr > 0 else None,
                            b.conductor if b.kr > 0 else None),
                           ("plastics", a.plastic, b.plastic),
                           ("thin dielectrics", a.thin_eta, b.thin_eta),
                           ("rough conductors", a.rough, b.rough),
                           ("rough dielectrics", a.rough_dielectric, b.rough_dielectric),
                           ("rough plastics", a.rough_plastic, b.rough_plastic)):
            if x is not None and y is not None and x != y:
                self.problem(i, f"two different {what}: rtref's surface has one")
                return None
        if (a.kr > 0 and b.kr > 0) and (a.conductor is None) != (b.conductor is None):
            self.problem(i, "a perfect mirror mixed with a conductor: rtref's surface has "
                            "one mirror lobe")
            return None
        if (a.one_sided and b.two_sided) or (b.one_sided and a.two_sided):
            self.problem(i, "an opaque lobe shaded from the front only mixed with one in a "
                            "'twosided': rtref's surface is one-sided or two-sided (put "
                            "both in the 'twosided', or neither)")
            return None
        if (a.kt > 0 or b.kt > 0) and (a.kh > 0 or b.kh > 0):
            self.problem(i, "a dielectric mixed with a thin dielectric: rtref's surface "
                            "transmits along one of them")
            return None
        if (a.texture is not None and b.kd > 0) or (b.texture is not None and a.kd > 0):
            self.problem(i, "a textured diffuse lobe mixed with another diffuse lobe (a "
                            "textured plastic's base is one): rtref's surface has one "
                            "diffuse colour (or texture)")
            return None
        if a.texture is not None and b.texture is not None:
            self.problem(i, "two textured lobes: rtref's surface has one texture")
            return None
        if a.mix is not None and b.mix is not None:
            self.problem(i, "two textured weights: rtref's surface has one")
            return None
        maps = {(p.lobe, p.name): p for p in a.maps + b.maps}
        out = _sum(a, b)
        out.maps = tuple(maps.values())
        if a.mix is not None or b.mix is not None:
            (weight, at0, at1), other = (a.mix, b) if a.mix is not None else (b.mix, a)
            out.mix = (weight, _sum(at0, other), _sum(at1, other))
        return out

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
                return _grey_mean(g)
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

    def mask(self, i: int, value, params, prefix: str, twosided: bool) -> Lobes | None:
        """``mask`` of ``opacity`` a (a constant, or a grey texture read at each hit:
        rtref.scene.textured): ``a`` times the nested BSDF plus ``1 - a``
        times a thin dielectric of relative index 1 (reflectance 0 at every angle: the
        ray goes straight on). Mitsuba samples the nested BSDF with probability ``a`` and
        else a null interaction of weight 1 (``src/bsdfs/mask.cpp``); its ``path``
        counts that as a bounce toward ``max_depth`` (the depth grows at every valid
        hit), treats it as a delta sample (``BSDFFlags::Delta`` includes ``Null``: no
        MIS weight when the ray then hits an emitter) and its shadow rays stop at the
        mask, all as rtref's path tracer does at a thin dielectric. ``volpath`` does
        neither (null hits are free and its shadow rays pass masks): refused there."""
        t = self.nodes.named(i, "opacity")
        a = value("opacity.value")
        kids = self.nodes.kids(i, "BSDF")
        if not self.is_image(t) and (a is None or a.size != 1 or not np.isfinite(a[0])):
            self.problem(i, "'opacity' must be a constant, a bitmap or a checkerboard")
            return None
        integrator = self.ms.integrator()
        if integrator is not None and integrator.class_name() != "PathIntegrator":
            self.problem(i, f"a mask under Mitsuba's {integrator.class_name()}, which passes "
                            "masks without a bounce and lets shadow rays through them; "
                            "rtref's mask is that of Mitsuba's 'path'")
            return None
        inner = self.lobes(kids[0] if kids else None, params, prefix + "nested_bsdf.",
                           twosided)
        if inner is None:
            return None
        if inner.kt > 0 or inner.kq > 0:
            self.problem(i, "a mask around a dielectric: rtref's surface transmits along "
                            "one of them")
            return None
        if inner.kh > 0 and inner.thin_eta != 1.0:
            self.problem(i, "a mask around a thin dielectric: rtref's surface has one")
            return None
        null = Lobes(kh=1.0, thin_eta=1.0)
        if self.is_image(t):
            return self._textured(i, self.grey(t, params, prefix + "opacity."), null, inner)
        a = float(np.clip(a[0], 0.0, 1.0))  # Mitsuba clips the opacity to [0, 1]
        return self._combine(i, null.scaled(1.0 - a), inner.scaled(a))


def _sum(a: Lobes, b: Lobes) -> Lobes:
    """``a + b`` lobe by lobe (no checks: :meth:`BsdfMapping._combine`)."""
    return Lobes(a.kd + b.kd, a.kd_color + b.kd_color, a.kr + b.kr, a.kt + b.kt,
                 a.ior if a.kt > 0 else b.ior, a.one_sided or b.one_sided,
                 a.texture or b.texture, a.conductor or b.conductor, a.kp + b.kp,
                 a.plastic or b.plastic, a.kh + b.kh, a.thin_eta or b.thin_eta,
                 a.kg + b.kg, a.rough or b.rough, a.kq + b.kq,
                 a.rough_dielectric or b.rough_dielectric, a.kc + b.kc,
                 a.rough_plastic or b.rough_plastic, maps=a.maps + b.maps,
                 two_sided=a.two_sided or b.two_sided)


def _grey_mean(g: GreyMap) -> float:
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
