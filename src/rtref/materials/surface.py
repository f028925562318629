"""The surface mixture ``f = k_d C/pi + k_s Phong_n + k_r Mirror + k_t Dielectric(eta)``.

One :class:`Materials` block holds every material of a scene as arrays; integrators gather
the row of the material hit (:meth:`Materials.at`) and call the lobe functions below.
The lobes themselves (eval, pdf, sample) are :mod:`rtref.materials.bsdf`; this module
holds the material rows and the geometry of reflection, refraction and Fresnel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtref.core.backend import Array3f, Bool, Color3f, Float, UInt32, dr

INV_PI = 1.0 / dr.pi
INV_TWO_PI = 0.5 / dr.pi


@dataclass
class Material:
    """One material's values (a row of :class:`Materials`, or all rows as arrays)."""

    color: Color3f = field(default_factory=Color3f)  # C, diffuse albedo
    kd: Float = field(default_factory=Float)  # diffuse weight 1 - ks - kr - kt
    ks: Float = field(default_factory=Float)  # Phong weight
    exponent: Float = field(default_factory=Float)  # Phong n
    kr: Float = field(default_factory=Float)  # mirror weight
    kt: Float = field(default_factory=Float)  # dielectric weight
    eta: Float = field(default_factory=Float)  # interior / exterior index of refraction
    emission: Color3f = field(default_factory=Color3f)  # emitted radiance
    schlick: Float = field(default_factory=Float)  # 1: the diffuse lobe is Schlick's BRDF
    roughness: Float = field(default_factory=Float)  # Schlick's r
    # Mitsuba's lobes (rtref.materials.mitsuba_lobes). None where the scene lacks the
    # lobe: a gathered row is loop state (the photon integrators carry a material), so
    # fields that are not there keep the kernels of scenes without them unchanged.
    tint: Color3f | None = None  # conductor: specular_reflectance
    cond_eta: Color3f | None = None  # conductor: eta (real part)
    cond_k: Color3f | None = None  # conductor: k (imaginary part)
    kp: Float | None = None  # plastic weight
    p_diffuse: Color3f | None = None  # plastic: D, the base's constant
    p_specular: Color3f | None = None  # plastic: the coat's tint
    p_eta: Float | None = None  # plastic: the coat's relative index
    p_w: Float | None = None  # plastic: share of the coat in sampling
    kh: Float | None = None  # thin dielectric weight
    h_eta: Float | None = None  # thin dielectric: relative index
    kg: Float | None = None  # rough conductor weight (rtref.materials.microfacet)
    g_alpha: Float | None = None  # rough conductor: alpha (alpha_u where anisotropic)
    g_alpha_v: Float | None = None  # rough conductor: alpha_v (a scene with anisotropy)
    g_beckmann: Float | None = None  # rough conductor: 1 Beckmann, 0 GGX
    g_eta: Color3f | None = None  # rough conductor: eta (real part)
    g_k: Color3f | None = None  # rough conductor: k (imaginary part)
    g_spec: Color3f | None = None  # rough conductor: specular_reflectance
    kq: Float | None = None  # rough dielectric weight (rtref.materials.rough_dielectric)
    q_alpha: Float | None = None  # rough dielectric: alpha (alpha_u where anisotropic)
    q_alpha_v: Float | None = None  # rough dielectric: alpha_v (a scene with anisotropy)
    q_beckmann: Float | None = None  # rough dielectric: 1 Beckmann, 0 GGX
    q_visible: Float | None = None  # rough dielectric: 1 visible normals sampled
    q_eta: Float | None = None  # rough dielectric: interior / exterior index
    kc: Float | None = None  # rough plastic weight (rtref.materials.rough_plastic)
    c_alpha: Float | None = None  # rough plastic: alpha
    c_beckmann: Float | None = None  # rough plastic: 1 Beckmann, 0 GGX
    c_visible: Float | None = None  # rough plastic: 1 visible normals sampled
    c_eta: Float | None = None  # rough plastic: the coat's relative index
    c_diffuse: Color3f | None = None  # rough plastic: K, the base's constant
    c_spec: Color3f | None = None  # rough plastic: the coat's tint
    c_w: Float | None = None  # rough plastic: specular_sampling_weight
    c_base: Float | None = None  # rough plastic: the row's start in the table
    c_table: object | None = None  # rough plastic: every row's table (not gathered)
    front: Float | None = None  # 1: the opaque lobes are black from the back (Mitsuba's)
    # The hit's shading tangent (Mitsuba's sh_frame.s), set by rtref.materials.shading
    # where the scene has an anisotropic lobe; never a row.
    frame_s: Array3f | None = None


# The fields each lobe reads; a scene without that lobe never gathers them.
LOBE_FIELDS = {
    "diffuse": ("color", "kd"), "phong": ("ks", "exponent"), "mirror": ("kr",),
    "dielectric": ("kt", "eta"), "emitters": ("emission",),
    "schlick": ("schlick", "roughness"), "conductor": ("tint", "cond_eta", "cond_k"),
    "plastic": ("kp", "p_diffuse", "p_specular", "p_eta", "p_w"), "thin": ("kh", "h_eta"),
    "rough": ("kg", "g_alpha", "g_beckmann", "g_eta", "g_k", "g_spec"),
    "rough_dielectric": ("kq", "q_alpha", "q_beckmann", "q_visible", "q_eta"),
    "rough_plastic": ("kc", "c_alpha", "c_beckmann", "c_visible", "c_eta", "c_diffuse",
                      "c_spec", "c_w", "c_base", "c_table"),
    "one_sided": ("front",),
}
# Fields of a lobe that only some scenes have (rows None elsewhere): anisotropic alpha_v.
OPTIONAL_FIELDS = {"rough": ("g_alpha_v",), "rough_dielectric": ("q_alpha_v",)}


class Materials:
    """Every material of a scene, structure of arrays."""

    def __init__(self, rows: Material):
        self.rows = rows

    def at(self, index: UInt32, active: Bool, effects) -> Material:
        """The materials of the hits ``index``: only the fields of the lobes that
        ``effects`` (an :class:`rtref.device.effects.Effects`) has; the others stay zero."""
        m = Material(Color3f(0.0), Float(0.0), Float(0.0), Float(0.0), Float(0.0),
                     Float(0.0), Float(1.0), Color3f(0.0), Float(0.0), Float(1.0))
        for lobe, names in LOBE_FIELDS.items():
            if getattr(effects, lobe, False):
                for name in names:
                    arr = getattr(self.rows, name)
                    # A table object is shared by every row: it is read, not gathered.
                    setattr(m, name, arr if not dr.is_array_v(arr) else
                            dr.gather(type(arr), arr, index, active))
        for lobe, names in OPTIONAL_FIELDS.items():
            for name in names:
                arr = getattr(self.rows, name)
                if getattr(effects, lobe, False) and arr is not None:
                    setattr(m, name, dr.gather(type(arr), arr, index, active))
                    # Loop state of the same structure as the shaded row's (the
                    # tangent itself is the hit's, set by rtref.materials.shading).
                    m.frame_s = Array3f(dr.zeros(Float, dr.width(index)))
        return m

    @property
    def anisotropic(self) -> bool:
        """Whether a lobe of the scene is anisotropic (its hits need a shading tangent)."""
        return any(getattr(self.rows, n) is not None for ns in OPTIONAL_FIELDS.values()
                   for n in ns)


def reflect(d: Array3f, n: Array3f) -> Array3f:
    """Mirror direction of incident direction ``d`` about unit ``n``: ``d - 2 (d.n) n``."""
    return dr.fma(n, -2.0 * dr.dot(d, n), d)


def fresnel_dielectric(cos_i: Float, eta: Float) -> tuple[Float, Float, Float]:
    """Unpolarised Fresnel reflectance of a smooth dielectric interface (exact, not Schlick).

    Parameters
    ----------
    cos_i : cosine between the direction toward the incident side and the normal that
        points *outside* (negative when the ray arrives from inside).
    eta : relative index of refraction, interior over exterior.

    Returns
    -------
    (F, cos_t, eta_it) : reflectance; cosine of the transmitted direction, signed like
    Mitsuba's ``fresnel()`` (negative, i.e. on the other side); and the ratio of
    indices ``eta_t / eta_i`` seen from the incident side. Past the critical angle
    F = 1 (total internal reflection) and cos_t = 0.
    """
    outside = cos_i >= 0
    eta_it = dr.select(outside, eta, dr.rcp(eta))
    eta_ti = dr.rcp(eta_it)
    # Snell: sin^2 t = (eta_i / eta_t)^2 sin^2 i
    cos_t_sqr = dr.fma(-dr.fma(-cos_i, cos_i, 1.0), eta_ti * eta_ti, 1.0)
    ci = dr.abs(cos_i)
    ct = dr.safe_sqrt(cos_t_sqr)
    a_s = dr.fma(-eta_it, ct, ci) / dr.fma(eta_it, ct, ci)
    a_p = dr.fma(-eta_it, ci, ct) / dr.fma(eta_it, ci, ct)
    F = 0.5 * (a_s * a_s + a_p * a_p)
    tir = cos_t_sqr <= 0
    F = dr.select(tir | (eta == 1), dr.select(tir, 1.0, 0.0), F)
    ct = dr.select(tir, 0.0, ct)
    return F, dr.select(outside, -ct, ct), eta_it


def refract(d: Array3f, n: Array3f, cos_i: Float, cos_t: Float, eta_it: Float) -> Array3f:
    """Refracted direction of incident direction ``d`` (toward the surface).

    ``n`` is the outward normal, ``cos_i = -d.n`` and ``cos_t``, ``eta_it`` come from
    :func:`fresnel_dielectric`: ``t = d / eta_it + n (cos_i / eta_it + cos_t)``.
    """
    eta_ti = dr.rcp(eta_it)
    return dr.normalize(dr.fma(n, dr.fma(cos_i, eta_ti, cos_t), d * eta_ti))


def facing(n: Array3f, wo: Array3f) -> Array3f:
    """The normal turned toward ``wo``: the one place that makes the opaque lobes
    two-sided (scene format: a surface seen from its back is shaded as from its front)."""
    return dr.select(dr.dot(n, wo) < 0, -n, n)
