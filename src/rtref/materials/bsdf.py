"""The surface mixture as a BSDF: ``eval``, ``pdf`` and ``sample`` for the path tracer.

``f = k_d C/pi + k_s Phong_n + k_r Mirror + k_t Dielectric(eta)`` (scene format), sampled
the way the report's DistributedShader chose a shader: a lobe with probability equal to
its weight (the weights sum to 1), then a direction from that lobe. The smooth lobes'
densities are combined (one-sample mixture, so ``pdf = k_d pdf_d + k_s pdf_s``) and the
delta lobes are flagged, so that the integrator applies MIS only where it can.

Conventions follow Mitsuba's: ``wi`` points toward the previous vertex (the camera side),
``wo`` toward the next one; both are unit world vectors. ``eval`` returns
``f(wi, wo) |cos theta_o|`` for the smooth lobes. The opaque lobes are two-sided (the
normal is turned toward ``wi``); the dielectric is not (its side decides the direction of
refraction). Radiance crossing the dielectric is scaled by ``(eta_i / eta_t)^2``, as
Mitsuba's ``dielectric`` does in radiance mode.

Lobes (the sampling density of each, solid angle):

- diffuse: cosine-weighted, ``pdf = cos(theta_o) / pi``;
- normalised Phong ``(n+2)/(2 pi) cos^n(alpha)``: ``alpha`` measured from the mirror
  direction of ``wi``, sampled as ``cos(alpha) = u^(1/(n+1))``, so
  ``pdf = (n+1)/(2 pi) cos^n(alpha)``; directions below the surface carry no value
  (Lafortune & Willems 1994);
- mirror and dielectric: deltas;
- Schlick's BRDF in place of the diffuse lobe where a surface asks for it
  (:mod:`rtref.materials.schlick`);
- Mitsuba's conductor (a tinted mirror), plastic (a delta and a cosine-sampled smooth
  part, shares ``k_p w`` and ``k_p (1 - w)``) and thin dielectric (deltas):
  :mod:`rtref.materials.mitsuba_lobes`;
- Mitsuba's rough conductor ``k_g`` (GGX or Beckmann microfacets, visible normals sampled):
  :mod:`rtref.materials.microfacet`;
- Mitsuba's rough dielectric ``k_q`` (microfacets that reflect and refract; one-sided,
  like the smooth dielectric): :mod:`rtref.materials.rough_dielectric`. It is smooth, so
  it is in the one-sample mixture; the other lobes' samplers never reach the side it
  transmits to (a scene mixing it with Phong, Schlick's BRDF or the rough conductor,
  whose samplers do, is refused: rtref.device.effects);
- Mitsuba's rough plastic ``k_c`` (a rough dielectric coat over a diffuse base, its
  transmittance tabulated as Mitsuba does): :mod:`rtref.materials.rough_plastic`.

The ranges of ``u1``: the smooth lobes first (diffuse, Phong, the plastic's smooth part,
the rough conductor, the rough plastic, the rough dielectric),
so that ``[0, c_s)`` picks them (:meth:`SurfaceBSDF.smooth_weight`), then the mirror,
the plastic's coat, the thin dielectric and the dielectric.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtref.core.backend import Array2f, Array3f, Bool, Color3f, Float, dr
from rtref.geometry.sampling import from_frame, square_to_cosine_hemisphere, square_to_phong_lobe
from rtref.materials import microfacet, mitsuba_lobes, rough_dielectric, rough_plastic, schlick
from rtref.materials.surface import Material, facing, fresnel_dielectric, reflect, refract

INV_PI = 1.0 / dr.pi
INV_TWO_PI = 0.5 / dr.pi


def _pow(x: Float, n: Float) -> Float:
    # power() goes through log2, so x = 0 needs its own case (0^0 = 1).
    return dr.select(x > 0, dr.power(x, n), dr.select(n == 0, 1.0, 0.0))


@dataclass
class BSDFSample:
    wo: Array3f = field(default_factory=Array3f)
    weight: Color3f = field(default_factory=Color3f)  # f |cos| / pdf, or a delta's weight
    pdf: Float = field(default_factory=Float)  # of the smooth lobes (0 for a delta)
    delta: Bool = field(default_factory=Bool)
    eta: Float = field(default_factory=Float)  # eta_t / eta_i crossed (1: reflected)
    valid: Bool = field(default_factory=Bool)


class SurfaceBSDF:
    """The mixture, specialised to the lobes present (an :class:`rtref.device.effects.Effects`)."""

    def __init__(self, effects):
        self.diffuse = effects.diffuse
        self.phong = effects.phong
        self.mirror = effects.mirror
        self.dielectric = effects.dielectric
        self.schlick = getattr(effects, "schlick", False)
        self.conductor = getattr(effects, "conductor", False)
        self.plastic = getattr(effects, "plastic", False)
        self.thin = getattr(effects, "thin", False)
        self.rough = getattr(effects, "rough", False)
        self.rough_dielectric = getattr(effects, "rough_dielectric", False)
        self.rough_plastic = getattr(effects, "rough_plastic", False)
        # Lobes whose sampling code is traced (rtref.lpe.filter prunes those no path
        # class needs). Their ranges on u1 stay, so the other lobes are picked as before.
        self.sample_smooth = True
        self.sample_delta = True

    @property
    def smooth(self) -> bool:
        return (self.diffuse or self.phong or self.plastic or self.rough
                or self.rough_dielectric or self.rough_plastic)

    def smooth_weight(self, m: Material) -> Float:
        """``k_d + k_s + k_p (1 - w) + k_g``: the share of the smooth lobes (of those the scene
        has) in sampling."""
        c = Float(0.0)
        if self.diffuse:
            c += m.kd
        if self.phong:
            c += m.ks
        if self.plastic:
            c += m.kp * (1.0 - m.p_w)
        if self.rough:
            c += m.kg
        if self.rough_plastic:
            c += m.kc
        if self.rough_dielectric:
            c += m.kq
        return c

    def diffuse_weight(self, m: Material) -> Float:
        """The part of :meth:`smooth_weight` with a diffuse lobe (Lambert's, the plastics'
        bases); where it is 0 the smooth lobes are glossy alone (Phong, Schlick's, the
        rough conductor and dielectric: the ``G`` of light path expressions)."""
        c = Float(0.0)
        if self.diffuse:
            c += dr.select(m.schlick > 0, 0.0, m.kd) if self.schlick else m.kd
        if self.plastic:
            c += m.kp * (1.0 - m.p_w)
        if self.rough_plastic:
            c += m.kc
        return c

    # ---- Smooth lobes: value and density ----
    def eval_pdf(self, m: Material, n: Array3f, wi: Array3f, wo: Array3f,
                 active: Bool = True, lobes=None) -> tuple[Color3f, Float]:
        """``f(wi, wo) |cos theta_o|`` of the smooth lobes, and their mixture density.

        ``lobes``: optional masks ``(D, G)`` (Bool or bool) keeping the value of the
        Lambert lobe (``D``) and of the glossy ones (Phong, Schlick's, the rough
        conductor: ``G``); the
        density is always the whole mixture's (light path expressions, rtref.lpe)."""
        keep_d, keep_g = (True, True) if lobes is None else lobes
        nf = facing(n, wi)
        cos_o = dr.dot(nf, wo)
        ok = active & (cos_o > 0) & (dr.dot(nf, wi) > 0)
        value, pdf = Color3f(0.0), Float(0.0)
        if self.diffuse:
            v_d, p_d = m.color * (INV_PI * cos_o), INV_PI * cos_o
            if self.schlick:
                is_s = m.schlick > 0
                v_d = dr.select(is_s, schlick.eval_cos(m.color, m.roughness, nf, wi, wo), v_d)
                p_d = dr.select(is_s, schlick.pdf(m.roughness, nf, wi, wo), p_d)
                if lobes is not None:
                    v_d = dr.select(dr.select(is_s, keep_g, keep_d), v_d, 0.0)
            elif lobes is not None:
                v_d = dr.select(keep_d, v_d, 0.0)
            value += v_d * m.kd
            pdf += p_d * m.kd
        if self.phong:
            cos_a = dr.maximum(dr.dot(reflect(-wi, nf), wo), 0.0)
            lobe = _pow(cos_a, m.exponent) * INV_TWO_PI
            v_s = Color3f(m.ks * (m.exponent + 2.0) * lobe * cos_o)
            value += v_s if lobes is None else dr.select(keep_g, v_s, 0.0)
            pdf += m.ks * (m.exponent + 1.0) * lobe
        if self.plastic:
            # The base seen through the coat: Lambert's lobe for light path expressions.
            t = (1.0 - fresnel_dielectric(dr.dot(nf, wi), m.p_eta)[0]) * (
                1.0 - fresnel_dielectric(cos_o, m.p_eta)[0])
            v_p = m.p_diffuse * (m.kp * t * INV_PI * cos_o)
            value += v_p if lobes is None else dr.select(keep_d, v_p, 0.0)
            pdf += m.kp * (1.0 - m.p_w) * INV_PI * cos_o
        if self.rough:
            v_g, p_g = microfacet.eval_pdf(m.g_alpha, m.g_beckmann > 0, m.g_eta, m.g_k,
                                           m.g_spec, nf, wi, wo,
                                           microfacet.aniso(m.g_alpha_v, m.frame_s))
            v_g = v_g * m.kg
            value += v_g if lobes is None else dr.select(keep_g, v_g, 0.0)
            pdf += m.kg * p_g
        if self.rough_plastic:
            v_c, p_c = rough_plastic.eval_pdf(m, nf, wi, wo, keep_d, keep_g)
            value += v_c * m.kc
            pdf += m.kc * p_c
        value, pdf = dr.select(ok, value, 0.0), dr.select(ok, pdf, 0.0)
        if self.rough_dielectric:
            v_q, p_q = rough_dielectric.eval_pdf(m.q_alpha, m.q_beckmann > 0,
                                                 m.q_visible > 0, m.q_eta, n, wi, wo,
                                                 microfacet.aniso(m.q_alpha_v, m.frame_s))
            v_q = Color3f(v_q * m.kq)
            value += dr.select(active, v_q if lobes is None else dr.select(keep_g, v_q, 0.0),
                               0.0)
            pdf += dr.select(active, m.kq * p_q, 0.0)
        return value, pdf

    def eval(self, m, n, wi, wo, active=True, lobes=None) -> Color3f:
        return self.eval_pdf(m, n, wi, wo, active, lobes)[0]

    def pdf(self, m, n, wi, wo, active=True) -> Float:
        return self.eval_pdf(m, n, wi, wo, active)[1]

    # ---- Delta lobes as deterministic branches (Whitted) ----
    def specular_split(self, m: Material, n: Array3f, d: Array3f, w_r):
        """The weights of the Mitsuba lobes' deltas for a ray of direction ``d`` hitting
        normal ``n``: ``w_r`` (the mirror's ``k_r``) with the conductor's Fresnel and
        the plastic's and the thin dielectric's reflections added (the mirror direction),
        and the thin dielectric's straight-through weight ``k_h (1 - R')`` (None where
        the scene has none)."""
        cos = dr.abs(dr.dot(d, n))
        if self.conductor:
            w_r = w_r * m.tint * mitsuba_lobes.fresnel_conductor(cos, m.cond_eta, m.cond_k)
        if self.plastic:
            w_r = w_r + m.p_specular * (m.kp * fresnel_dielectric(cos, m.p_eta)[0])
        w_t = None
        if self.thin:
            R = mitsuba_lobes.thin_reflectance(cos, m.h_eta)
            w_r, w_t = w_r + m.kh * R, m.kh * (1.0 - R)
        return w_r, w_t

    def dielectric_start(self, m: Material) -> Float:
        """Where the dielectric's range on ``u1`` begins: past the smooth lobes, the
        mirror, the plastic's coat and the thin dielectric."""
        c = self.smooth_weight(m) + (m.kr if self.mirror else 0.0)
        if self.plastic:
            c = c + m.kp * m.p_w
        if self.thin:
            c = c + m.kh
        return c

    # ---- Sampling ----
    def sample(self, m: Material, n: Array3f, wi: Array3f, u1: Float, u2: Array2f,
               active: Bool = True) -> BSDFSample:
        """Pick a lobe with probability by weight (``u1``), then a direction (``u2``)."""
        nf = facing(n, wi)
        bs = BSDFSample(Array3f(0.0), Color3f(0.0), Float(0.0), Bool(False), Float(1.0),
                        Bool(False))
        # Lobe boundaries on u1: [0, kd) diffuse, [kd, kd+ks) Phong, then the plastic's
        # smooth part, the rough conductor, mirror, the plastic's coat, thin dielectric,
        # dielectric. Weights
        # the scene lacks are zero, so their ranges are empty.
        c_d = m.kd if self.diffuse else Float(0.0)
        c_s = c_d + (m.ks if self.phong else 0.0)
        c_g = c_s
        if self.plastic:
            c_s = c_s + m.kp * (1.0 - m.p_w)
        c_q = c_s
        if self.rough:
            c_s = c_s + m.kg
        c_p = c_s
        if self.rough_plastic:
            c_s = c_s + m.kc
        c_k = c_s
        if self.rough_dielectric:
            c_s = c_s + m.kq
        c_r = c_s + (m.kr if self.mirror else 0.0)
        c_c = c_r + m.kp * m.p_w if self.plastic else c_r
        c_h = c_c + m.kh if self.thin else c_c
        if self.smooth and self.sample_smooth:
            pick = active & (u1 < c_s) & (dr.dot(nf, wi) > 0)
            wo = Array3f(0.0)
            if self.diffuse:
                wo = from_frame(nf, square_to_cosine_hemisphere(u2))
                if self.schlick:
                    # Re-use u1 inside the lobe to choose Schlick's sampling strategy.
                    ggx = u1 < 0.5 * c_d
                    wo_s = schlick.sample(m.roughness, nf, wi, ggx, u2)
                    wo = dr.select(m.schlick > 0, wo_s, wo)
            if self.phong:
                wo_s = from_frame(reflect(-wi, nf), square_to_phong_lobe(u2, m.exponent))
                wo = dr.select(u1 >= c_d, wo_s, wo) if self.diffuse else wo_s
            if self.plastic:
                wo_p = from_frame(nf, square_to_cosine_hemisphere(u2))
                wo = dr.select(u1 >= c_g, wo_p, wo) if self.diffuse or self.phong else wo_p
            if self.rough:
                wo_q = microfacet.sample(m.g_alpha, m.g_beckmann > 0, nf, wi, u2,
                                         microfacet.aniso(m.g_alpha_v, m.frame_s))
                wo = dr.select(u1 >= c_q, wo_q, wo) if (
                    self.diffuse or self.phong or self.plastic) else wo_q
            if self.rough_plastic:
                # Re-use u1 inside the lobe to choose the coat or the base.
                u = (u1 - c_p) / dr.maximum(m.kc, 1e-12)
                wo_c = rough_plastic.sample(m, nf, wi, u, u2)
                wo = dr.select(u1 >= c_p, wo_c, wo) if (
                    self.diffuse or self.phong or self.plastic or self.rough) else wo_c
            if self.rough_dielectric:
                # Re-use u1 inside the lobe to choose reflection or refraction.
                u = (u1 - c_k) / dr.maximum(m.kq, 1e-12)
                wo_k, good = rough_dielectric.sample(
                    m.q_alpha, m.q_beckmann > 0, m.q_visible > 0, m.q_eta, n, wi, u, u2,
                    microfacet.aniso(m.q_alpha_v, m.frame_s))
                pick &= (u1 < c_k) | good
                wo = dr.select(u1 >= c_k, wo_k, wo) if (
                    self.diffuse or self.phong or self.plastic or self.rough
                    or self.rough_plastic) else wo_k
            value, pdf = self.eval_pdf(m, n, wi, wo, pick)
            ok = pick & (pdf > 0)
            bs.wo = dr.select(ok, wo, bs.wo)
            bs.pdf = dr.select(ok, pdf, 0.0)
            bs.weight = dr.select(ok, value / pdf, bs.weight)
            bs.valid |= ok
            if self.rough_dielectric:
                ci = dr.dot(n, wi)
                crossed = ok & (ci * dr.dot(n, wo) < 0)
                bs.eta = dr.select(crossed, dr.select(ci > 0, m.q_eta, dr.rcp(m.q_eta)),
                                   bs.eta)
        if self.mirror and self.sample_delta:
            pick = active & (u1 >= c_s) & (u1 < c_r)
            bs.wo = dr.select(pick, reflect(-wi, nf), bs.wo)
            w_r = Color3f(1.0)
            if self.conductor:
                w_r = m.tint * mitsuba_lobes.fresnel_conductor(dr.dot(nf, wi), m.cond_eta,
                                                               m.cond_k)
            bs.weight = dr.select(pick, w_r, bs.weight)
            bs.delta |= pick
            bs.valid |= pick
        if self.plastic and self.sample_delta:
            pick = active & (u1 >= c_r) & (u1 < c_c)
            F = fresnel_dielectric(dr.dot(nf, wi), m.p_eta)[0]
            bs.wo = dr.select(pick, reflect(-wi, nf), bs.wo)
            bs.weight = dr.select(pick, m.p_specular * (F / dr.maximum(m.p_w, 1e-12)),
                                  bs.weight)
            bs.delta |= pick
            bs.valid |= pick
        if self.thin and self.sample_delta:
            pick = active & (u1 >= c_c) & (u1 < c_h)
            # Re-use u1 inside the lobe: reflect with probability R'.
            u = (u1 - c_c) / dr.maximum(m.kh, 1e-12)
            refl = u < mitsuba_lobes.thin_reflectance(dr.dot(nf, wi), m.h_eta)
            bs.wo = dr.select(pick, dr.select(refl, reflect(-wi, nf), -wi), bs.wo)
            bs.weight = dr.select(pick, Color3f(1.0), bs.weight)
            bs.delta |= pick
            bs.valid |= pick
        if self.dielectric and self.sample_delta:
            c_r = c_h  # the dielectric's range starts past the others
            pick = active & (u1 >= c_r) & (m.kt > 0)
            # Re-use u1 inside the lobe: reflect with probability F.
            u = (u1 - c_r) / dr.maximum(m.kt, 1e-12)
            cos_i = dr.dot(wi, n)
            F, cos_t, eta_it = fresnel_dielectric(cos_i, m.eta)
            refl = u < F
            wo_t = refract(-wi, n, cos_i, cos_t, eta_it)
            bs.wo = dr.select(pick, dr.select(refl, reflect(-wi, n), wo_t), bs.wo)
            scale = dr.select(refl, 1.0, dr.rcp(eta_it * eta_it))
            bs.weight = dr.select(pick, Color3f(scale), bs.weight)
            bs.eta = dr.select(pick & ~refl, eta_it, bs.eta)
            bs.delta |= pick
            bs.valid |= pick
        return bs
