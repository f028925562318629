"""Two Mitsuba 3 BSDF plugins in Python that make the converted mixtures exact.

``convert(scene, plugins=True)`` uses them where Mitsuba's own plugins are not exact;
call :func:`register` (``to_dict`` does) before ``mitsuba.load_dict`` or
``mitsuba.load_file``. They are rtref's definitions written against Mitsuba's BSDF
interface, so a comparison then tests rtref's integrators, sampling, geometry and
textures against Mitsuba's with the same surfaces.

``rtref_phong`` (``exponent`` n). The scene format's normalised modified Phong lobe,
white: ``f cos = (n+2)/(2 pi) cos^n(alpha) cos(theta_o)``, alpha between the mirror
direction of ``wi`` and ``wo``, zero below the surface; sampled as ``cos(alpha) =
u^(1/(n+1))`` about the mirror direction (density ``(n+1)/(2 pi) cos^n(alpha)``), a
direction below the surface being an invalid sample (Lafortune & Willems 1994;
``rtref.materials.bsdf``). One-sided; the converter wraps it in ``twosided``.

``rtref_blend`` (``weight`` w, ``bsdf_0``, ``bsdf_1``): ``(1 - w) f_0 + w f_1``, like
``blendbsdf``, but with the one-sample estimator rtref's mixture uses. Mitsuba 3.8.0 -
3.9.1's ``blendbsdf.sample`` (commit bcc10a142, "fix incorrect sampling weight") returns
``(w f_1 p_1 + (1 - w) f_0) / (w p_1 + (1 - w) p_0)`` for a sample of child 1, also when
that sample is a delta (a mirror or a dielectric's reflection), whose ``p_1`` is a
discrete probability and not a density: the smooth child's value then leaks into the
delta's weight and tints it toward the smooth lobe's colour (measured: a glass sphere
with 30% diffuse orange renders 1.5% too dark, its reflections up to 54% too dark in
blue). Here a delta sample keeps its child's weight (``w f_1 / (w p_1)`` with the deltas
cancelling), and a smooth sample gets the mixture of both children's smooth parts,
exactly as Mitsuba does for it.
"""

from __future__ import annotations

__all__ = ["PLUGINS", "register"]

PLUGINS = ("rtref_blend", "rtref_phong")
_registered: set[str] = set()


def register() -> None:
    """Register ``rtref_blend`` and ``rtref_phong`` for Mitsuba's current variant
    (idempotent). The variant must be a vectorised or scalar RGB variant."""
    from rtref.convert.to_dict import mitsuba_module

    mi = mitsuba_module()
    variant = mi.variant()
    if variant in _registered:
        return
    blend, phong = _classes(mi)
    mi.register_bsdf("rtref_blend", lambda props: blend(props))
    mi.register_bsdf("rtref_phong", lambda props: phong(props))
    _registered.add(variant)


def _classes(mi):
    import drjit as dr

    Flags = mi.BSDFFlags

    class Blend(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.w = float(props["weight"])
            self.b0, self.b1 = props["bsdf_0"], props["bsdf_1"]
            self.m_components = [self.b0.flags(i) for i in range(self.b0.component_count())]
            self.m_components += [self.b1.flags(i) for i in range(self.b1.component_count())]
            self.m_flags = self.b0.flags() | self.b1.flags()

        def sample(self, ctx, si, sample1, sample2, active=True):
            w = self.w
            m1 = active & (sample1 <= w)
            m0 = active & (sample1 > w)
            bs0, r0 = self.b0.sample(ctx, si, (sample1 - w) / (1.0 - w), sample2, m0)
            bs1, r1 = self.b1.sample(ctx, si, sample1 / w, sample2, m1)
            # ---- Smooth samples: the mixture of both children's smooth parts ----
            e1, p1 = self.b1.eval_pdf(ctx, si, bs0.wo, m0)
            e0, p0 = self.b0.eval_pdf(ctx, si, bs1.wo, m1)
            pdf0 = (1.0 - w) * bs0.pdf + w * p1
            pdf1 = w * bs1.pdf + (1.0 - w) * p0
            mix0 = ((1.0 - w) * r0 * bs0.pdf + w * e1) * dr.select(pdf0 > 0, dr.rcp(pdf0), 0.0)
            mix1 = (w * r1 * bs1.pdf + (1.0 - w) * e0) * dr.select(pdf1 > 0, dr.rcp(pdf1), 0.0)
            # ---- Delta samples: the child's own weight ----
            delta0 = mi.has_flag(bs0.sampled_type, Flags.Delta)
            delta1 = mi.has_flag(bs1.sampled_type, Flags.Delta)
            res0 = dr.select(delta0, r0, mix0)
            res1 = dr.select(delta1, r1, mix1)
            bs = mi.BSDFSample3f()
            bs.wo = dr.select(m1, bs1.wo, bs0.wo)
            bs.pdf = dr.select(m1, dr.select(delta1, w * bs1.pdf, pdf1),
                               dr.select(delta0, (1.0 - w) * bs0.pdf, pdf0))
            bs.eta = dr.select(m1, bs1.eta, bs0.eta)
            bs.sampled_type = dr.select(m1, bs1.sampled_type, bs0.sampled_type)
            n0 = mi.UInt32(self.b0.component_count())
            bs.sampled_component = dr.select(m1, bs1.sampled_component + n0,
                                             bs0.sampled_component)
            value = dr.select(m1, res1, res0)
            return bs, dr.select(active, value, 0.0)

        def eval(self, ctx, si, wo, active=True):
            return ((1.0 - self.w) * self.b0.eval(ctx, si, wo, active)
                    + self.w * self.b1.eval(ctx, si, wo, active))

        def pdf(self, ctx, si, wo, active=True):
            return ((1.0 - self.w) * self.b0.pdf(ctx, si, wo, active)
                    + self.w * self.b1.pdf(ctx, si, wo, active))

        def eval_pdf(self, ctx, si, wo, active=True):
            v0, p0 = self.b0.eval_pdf(ctx, si, wo, active)
            v1, p1 = self.b1.eval_pdf(ctx, si, wo, active)
            return (1.0 - self.w) * v0 + self.w * v1, (1.0 - self.w) * p0 + self.w * p1

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"rtref_blend[weight={self.w}]"

    class Phong(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.n = float(props["exponent"])
            flags = Flags.GlossyReflection | Flags.FrontSide
            self.m_components = [flags]
            self.m_flags = flags

        def _lobe(self, si, wo, active=True):
            cos_i = mi.Frame3f.cos_theta(si.wi)
            cos_o = mi.Frame3f.cos_theta(wo)
            cos_a = dr.maximum(dr.dot(mi.reflect(si.wi), wo), 0.0)
            # power() goes through log2: 0^0 = 1 needs its own case, as in rtref.
            c_n = dr.select(cos_a > 0, dr.power(cos_a, self.n), 1.0 if self.n == 0 else 0.0)
            ok = active & (cos_i > 0) & (cos_o > 0)
            return ok, c_n * (0.5 / dr.pi), cos_o

        def eval(self, ctx, si, wo, active=True):
            ok, lobe, cos_o = self._lobe(si, wo, active)
            return dr.select(ok, mi.Color3f((self.n + 2.0) * lobe * cos_o), 0.0)

        def pdf(self, ctx, si, wo, active=True):
            ok, lobe, _ = self._lobe(si, wo, active)
            return dr.select(ok, (self.n + 1.0) * lobe, 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            ok, lobe, cos_o = self._lobe(si, wo, active)
            return (dr.select(ok, mi.Color3f((self.n + 2.0) * lobe * cos_o), 0.0),
                    dr.select(ok, (self.n + 1.0) * lobe, 0.0))

        def sample(self, ctx, si, sample1, sample2, active=True):
            cos_a = dr.power(sample2.x, 1.0 / (self.n + 1.0))
            sin_a = dr.safe_sqrt(1.0 - cos_a * cos_a)
            s, c = dr.sincos(2.0 * dr.pi * sample2.y)
            wo = mi.Frame3f(mi.reflect(si.wi)).to_world(mi.Vector3f(sin_a * c, sin_a * s, cos_a))
            ok, lobe, cos_o = self._lobe(si, wo, active)
            bs = mi.BSDFSample3f()
            bs.wo = wo
            bs.pdf = dr.select(ok, (self.n + 1.0) * lobe, 0.0)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(+Flags.GlossyReflection)
            bs.sampled_component = mi.UInt32(0)
            weight = (self.n + 2.0) / (self.n + 1.0) * cos_o
            return bs, dr.select(ok & (bs.pdf > 0), mi.Color3f(weight), 0.0)

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"rtref_phong[exponent={self.n}]"

    return Blend, Phong
