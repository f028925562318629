"""Mitsuba 3's ``roughdielectric`` (Walter et al. 2007; isotropic GGX and Beckmann) as a
smooth lobe ``k_q`` of rtref's mixture that reflects and transmits (the formulas of
Mitsuba 3's ``roughdielectric.cpp`` and ``microfacet.h``; the lobe's place in the mixture
is :mod:`rtref.materials.bsdf`; ``D`` and ``G1`` are :mod:`rtref.materials.microfacet`'s).

``n`` is the outward normal (the lobe is one-sided: the side of ``wi`` decides the
indices), ``c_i = n.wi``, ``c_o = n.wo``, ``eta`` the interior over the exterior index and
``e = eta`` where ``c_i > 0``, else ``1 / eta`` (``eta_t / eta_i`` seen from ``wi``):

- reflection (``c_i c_o > 0``): ``m = normalize(wi + wo)``; transmission:
  ``m = normalize(wi + e wo)``; either turned to ``n.m > 0``;
- ``f cos theta_o = F D G / (4 |c_i|)`` reflected and
  ``|(1 - F) D G (wi.m) (wo.m) / (c_i (wi.m + e wo.m)^2)|`` transmitted, ``F`` the
  dielectric Fresnel reflectance at ``wi.m`` and ``G = G1(wi, m) G1(wo, m)``. The
  transmitted value holds the radiance scale ``(eta_i / eta_t)^2`` of a crossing, as
  rtref's smooth dielectric (and Mitsuba in radiance mode) applies it: it cancels the
  ``e^2`` of the Jacobian.

Sampling, as Mitsuba's: a normal ``m`` seen from ``wi`` turned to ``n``'s side, drawn from
the visible normals (``sample_visible``, the default) or from ``D(m) cos theta_m`` with
alpha scaled by ``1.2 - 0.2 sqrt(|c_i|)`` (Walter's trick); then reflection with
probability ``F``, else refraction. The density is the sampler's:
``p_m(m) F |dm/dwo|`` (``1 - F`` transmitted), ``|dm/dwo| = 1 / (4 |wo.m|)`` reflected,
``e^2 |wo.m| / (wi.m + e wo.m)^2`` transmitted; ``p_m`` is Mitsuba's except that
Beckmann's visible normals use the exact Smith masking (as the rough conductor's density
does, :mod:`rtref.materials.microfacet`), so the estimator stays unbiased against the
lobe's value. Mitsuba 3's own ``sample`` weight without ``sample_visible``
(``G (wi.m) / (c_i cos theta_m)``) leaves out the ratio ``D / D_scaled`` of the scaled
sampler, so its weight differs from its ``eval / pdf`` there; rtref's is ``eval / pdf``.

Anisotropic lobes (``aniso = (alpha_v, s)``, ``alpha`` then ``alpha_u``) use
:mod:`rtref.materials.microfacet`'s anisotropic ``D``, ``G1`` and visible normals in the
frame ``(s, n x s, n)``; they sample visible normals only (the reader refuses Walter's
sampler for them).
"""

from __future__ import annotations

from rtref.core.backend import Array2f, Array3f, Bool, Float, dr
from rtref.geometry.sampling import from_frame
from rtref.materials.microfacet import (
    ALPHA_MIN,
    distribution,
    distribution_aniso,
    sin2,
    smith_g1,
    smith_g1_aniso,
    smith_g1_exact,
    to_local,
    visible_normal,
)
from rtref.materials.surface import fresnel_dielectric, reflect, refract


def _sample_alpha(alpha: Float, visible: Bool, cos_i: Float) -> Float:
    return dr.select(visible, alpha, alpha * (1.2 - 0.2 * dr.sqrt(dr.abs(cos_i))))


def eval_pdf(alpha, beckmann: Bool, visible: Bool, eta: Float, n: Array3f, wi: Array3f,
             wo: Array3f, aniso=None) -> tuple[Float, Float]:
    """``f(wi, wo) |cos theta_o|`` (grey) and the sampling density (module docstring);
    ``aniso``: None, or ``(alpha_v, s)``."""
    alpha = dr.maximum(alpha, ALPHA_MIN)
    ci, co = dr.dot(n, wi), dr.dot(n, wo)
    refl = ci * co > 0
    e = dr.select(ci > 0, eta, dr.rcp(eta))
    m = dr.normalize(wi + wo * dr.select(refl, 1.0, e))
    m = dr.mulsign(m, dr.dot(n, m))
    cm, im, om = dr.dot(n, m), dr.dot(wi, m), dr.dot(wo, m)
    if aniso is None:
        D = distribution(alpha, beckmann, cm, sin2(n, m))
        G = smith_g1(alpha, beckmann, ci, im) * smith_g1(alpha, beckmann, co, om)
    else:
        av, s = dr.maximum(aniso[0], ALPHA_MIN), aniso[1]
        li, lo = to_local(s, n, wi), to_local(s, n, wo)
        D = distribution_aniso(alpha, av, beckmann, to_local(s, n, m))
        G = smith_g1_aniso(alpha, av, beckmann, li, im) * \
            smith_g1_aniso(alpha, av, beckmann, lo, om)
    F = fresnel_dielectric(im, eta)[0]
    denom = im + e * om
    v_r = F * D * G / (4.0 * dr.abs(ci))
    v_t = dr.abs((1.0 - F) * D * G * im * om / (ci * denom * denom))
    active = (ci != 0) & (co != 0)
    value = dr.select(active, dr.select(refl, v_r, v_t), 0.0)
    # The density: Mitsuba's side tests, then the normal's density times the Jacobian.
    ok = active & (im * ci > 0) & (om * co > 0)
    dm_dwo = dr.select(refl, dr.rcp(4.0 * om), e * e * om / (denom * denom))
    ci_up, im_up = dr.abs(ci), dr.abs(im)  # wi turned to n's side, as Mitsuba samples
    if aniso is None:
        a_s = _sample_alpha(alpha, visible, ci)
        p_vis = D * smith_g1_exact(alpha, beckmann, ci_up, im_up) * im_up / ci_up
        p_walter = distribution(a_s, beckmann, cm, sin2(n, m)) * cm
        p_m = dr.select(visible, p_vis, p_walter)
    else:
        # G1 is even in v (its sign test is on v.m v_z), so wi's own coordinates serve.
        p_m = D * smith_g1_aniso(alpha, av, beckmann, li, im, exact=True) * im_up / ci_up
    prob = p_m * dr.select(refl, F, 1.0 - F)
    pdf = dr.select(ok, prob * dr.abs(dm_dwo), 0.0)
    return dr.select(dr.isfinite(value), value, 0.0), dr.select(dr.isfinite(pdf), pdf, 0.0)


def _walter_normal(alpha: Float, beckmann: Bool, up: Array3f, u: Array2f) -> Array3f:
    """A normal of density ``D(m) cos theta_m`` about ``up`` (Mitsuba's
    ``sample_visible = false``)."""
    # tan^2 theta_m of each distribution's inverted CDF: the normal built from it keeps
    # its angle where alpha is small. Through cos theta_m = 1 / sqrt(1 + tan^2), float32
    # rounds cos to 1 or to its next value below for alpha ~ 1e-4 (angles of 0 or 3.5e-4
    # only), a sampler whose density is not the one evaluated: 10-15 % too little light
    # through Beckmann glass of alpha 1e-4.
    a2 = alpha * alpha
    t2 = dr.select(beckmann, -a2 * dr.log(1.0 - u.x), a2 * u.x / (1.0 - u.x))
    t = dr.sqrt(t2)
    sp, cp = dr.sincos(2.0 * dr.pi * u.y)
    return from_frame(up, dr.normalize(Array3f(cp * t, sp * t, 1.0)))


def sample(alpha, beckmann: Bool, visible: Bool, eta: Float, n: Array3f, wi: Array3f,
           u1: Float, u2: Array2f, aniso=None) -> tuple[Array3f, Bool]:
    """A direction ``wo`` (module docstring), ``u1`` in [0, 1) choosing reflection; and
    whether it counts: a normal facing away from ``wi`` (Walter's sampler draws them),
    a reflection below or a refraction above the surface (about a steep normal) is
    dropped, as Mitsuba's masking gives it weight 0: its direction would be evaluated
    about another normal or as the other event, whose density does not count it."""
    alpha = dr.maximum(alpha, ALPHA_MIN)
    ci = dr.dot(n, wi)
    up = dr.mulsign(n, ci)  # the normal on wi's side
    m_vis = visible_normal(alpha, beckmann, up, wi, u2, aniso=aniso)
    if aniso is None:
        m_w = _walter_normal(_sample_alpha(alpha, visible, ci), beckmann, up, u2)
        m_vis = dr.select(visible, m_vis, m_w)
    m = dr.mulsign(m_vis, ci)  # turned to n's side
    im = dr.dot(wi, m)
    F, cos_t, eta_it = fresnel_dielectric(im, eta)
    wo_t = refract(-wi, m, im, cos_t, eta_it)
    refl = u1 <= F
    wo = dr.select(refl, reflect(-wi, m), wo_t)
    return wo, ((ci * dr.dot(n, wo) > 0) == refl) & (im * ci > 0)


def rows(surfaces) -> dict[str, list]:
    """The device rows of the rough dielectric for ``surfaces``
    (rtref.scene.description): ``name -> one value per surface``."""
    out: dict[str, list] = {name: [] for name in (
        "kq", "q_alpha", "q_beckmann", "q_visible", "q_eta")}
    for s in surfaces:
        q = s.rough_dielectric if s.kq > 0 else None
        out["kq"].append(s.kq if q is not None else 0.0)
        out["q_alpha"].append(float(q.alpha) if q else 0.1)
        out["q_beckmann"].append(1.0 if q and q.distribution == "beckmann" else 0.0)
        out["q_visible"].append(1.0 if q is None or q.sample_visible else 0.0)
        out["q_eta"].append(float(q.eta) if q else 1.5)
    # alpha_v only where a lobe is anisotropic: the other scenes' kernels stay as they were.
    if any(s.kq > 0 and s.rough_dielectric.alpha_v is not None for s in surfaces):
        out["q_alpha_v"] = [a if v is None else v for a, v in zip(
            out["q_alpha"], (s.rough_dielectric.alpha_v if s.kq > 0 else None
                             for s in surfaces), strict=True)]
    return out
