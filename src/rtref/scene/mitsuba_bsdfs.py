"""Pass 2 of the Mitsuba reader, BSDF trees: a Mitsuba BSDF tree to rtref's surface
mixture. Its leaves are :mod:`rtref.scene.mitsuba_leaf_bsdfs` (:class:`LeafBsdfMapping`,
which this extends); here they are mixed: ``blendbsdf`` (a constant or textured weight),
``mask`` (a thin dielectric of index 1 in the mix), ``twosided``, and the ``bumpmap`` or
``normalmap`` outermost.
"""

from __future__ import annotations

import numpy as np

from rtref.scene.mitsuba_leaf_bsdfs import LeafBsdfMapping, Lobes, grey_mean
from rtref.scene.mitsuba_values import arr
from rtref.scene.surface import Surface
from rtref.scene.textured import GreyMap, TexturedMix

__all__ = ["BsdfMapping", "Lobes"]


class BsdfMapping(LeafBsdfMapping):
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

        leaves = {"diffuse": self.diffuse, "conductor": self.conductor,
                  "roughconductor": self.rough_conductor, "plastic": self.plastic,
                  "roughplastic": self.rough_plastic, "thindielectric": self.thin_dielectric,
                  "dielectric": self.dielectric, "roughdielectric": self.rough_dielectric}
        if plugin in leaves:
            return leaves[plugin](i, value, params, prefix, twosided)
        if plugin == "mask":
            return self.mask(i, value, params, prefix, twosided)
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
        m = grey_mean(weight)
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
