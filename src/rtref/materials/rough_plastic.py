"""Mitsuba 3's ``roughplastic`` (isotropic GGX and Beckmann) as a smooth lobe ``k_c`` of
rtref's mixture: a rough dielectric coat over a diffuse base (the model of Mitsuba 3's
``roughplastic.cpp``; the microfacet functions are :mod:`rtref.materials.microfacet`'s,
the lobe's place in the mixture :mod:`rtref.materials.bsdf`). One-sided, above the
surface only, like Mitsuba's (the reader's ``twosided`` makes it two-sided).

With ``h`` the half vector of ``wi`` and ``wo``, ``F`` the coat's dielectric Fresnel
reflectance at ``wi.h`` and ``c_i``, ``c_o`` the cosines::

    f cos theta_o = s F D(h) G / (4 c_i)  +  K t(c_i) t(c_o) c_o / pi,
    K = d / (1 - R (d if nonlinear else 1)) / eta^2,

``s`` the specular tint, ``d`` the diffuse reflectance. As Mitsuba does, ``t(mu)`` (the
coat's external transmittance: the rough dielectric's transmitted share, masked, for
light arriving at ``cos theta = mu``) is a table of 64 values, ``mu`` evenly spaced over
[0, 1] (``1e-6`` at 0) and read with linear interpolation, each value a 32 x 32
Gauss-Legendre quadrature over the visible normals (128 x 128 from inside); ``R`` (the
internal reflectance) is ``2 mean(r(mu) mu)`` over the same 64 ``mu``, ``r`` the
quadrature of the masked reflection from inside (index ``1 / eta``). rtref computes
both in float32 with its own sampler of visible normals (:func:`tables`), so they
agree with Mitsuba's to float rounding (tests/test_bsdf_rough_plastic.py).

Sampling, as Mitsuba's: the coat (a reflected microfacet normal, visible or by
``D cos``) with probability ``P_s = (1 - t_i) w / ((1 - t_i) w + t_i (1 - w))``, ``w``
Mitsuba's ``specular_sampling_weight``, else the cosine-weighted hemisphere; the density
is ``P_s p_coat + (1 - P_s) c_o / pi``, with the exact Smith masking for Beckmann's
visible normals (the rough conductor's rule).
"""

from __future__ import annotations

import functools

import numpy as np

from rtref.core.backend import Array2f, Array3f, Bool, Color3f, Float, UInt32, dr
from rtref.geometry.sampling import from_frame, square_to_cosine_hemisphere
from rtref.materials.microfacet import (
    ALPHA_MIN,
    distribution,
    sin2,
    smith_g1,
    smith_g1_exact,
    visible_normal,
)
from rtref.materials.mitsuba_lobes import diffuse_terms
from rtref.materials.rough_dielectric import _walter_normal
from rtref.materials.surface import fresnel_dielectric, refract

RES = 64  # Mitsuba's MI_ROUGH_TRANSMITTANCE_RES


class Table:
    """Every rough plastic's transmittance table, ``RES`` values per material row, as one
    device array. A plain object inside a gathered material: loops and selects carry it
    through untouched, and kernels gather from it (it is never a literal)."""

    def __init__(self, values: np.ndarray):
        self.data = Float(np.asarray(values, np.float32))
        dr.make_opaque(self.data)

    def lookup(self, base: Float, mu: Float, active: Bool) -> Float:
        """Mitsuba's ``lerp_gather`` of the row starting at ``base`` at ``mu``."""
        x = dr.clip(mu, 0.0, 1.0) * float(RES - 1)
        i = dr.minimum(UInt32(x), RES - 2)
        at = UInt32(base) + i
        v0 = dr.gather(Float, self.data, at, active)
        v1 = dr.gather(Float, self.data, at + 1, active)
        return dr.lerp(v0, v1, x - Float(i))


def _quadrature(alpha: float, beckmann: bool, eta: float, transmit: bool) -> np.ndarray:
    """Mitsuba's ``eval_transmittance`` (``transmit``) or ``eval_reflectance`` at the
    ``RES`` cosines, for light from the side of relative index ``eta``."""
    res = 32 if eta > 1 else 128
    x, w = (a.astype(np.float32) for a in np.polynomial.legendre.leggauss(res))
    nx, ny = np.meshgrid(x, x)
    wx, wy = np.meshgrid(w, w)
    mu = np.maximum(1e-6, np.linspace(0, 1, RES, dtype=np.float32))
    n = res * res
    half = np.float32(0.5)
    u = Array2f(Float(np.tile(nx.ravel() * half + half, RES)),
                Float(np.tile(ny.ravel() * half + half, RES)))
    weight = np.tile((wx * wy).ravel() * np.float32(0.25), RES)
    m_u = np.repeat(mu, n)
    wi = Array3f(dr.sqrt(1.0 - Float(m_u) * Float(m_u)), 0.0, Float(m_u))
    z = Array3f(0.0, 0.0, 1.0)
    a = Float(max(alpha, ALPHA_MIN))
    beck = Bool(beckmann)
    m = visible_normal(a, beck, z, wi, u, concentric=True)
    im = dr.dot(wi, m)
    F, cos_t, eta_it = fresnel_dielectric(im, Float(eta))
    if transmit:
        wo = refract(-wi, m, im, cos_t, eta_it)
        g = smith_g1(a, beck, wo.z, dr.dot(wo, m)) * (1.0 - F)
        g = dr.select(wo.z * wi.z >= 0, 0.0, g)
    else:
        wo = dr.fma(m, 2.0 * im, -wi)
        g = smith_g1(a, beck, wo.z, dr.dot(wo, m)) * F
        g = dr.select((wo.z <= 0) | (wi.z <= 0), 0.0, g)
    # float32 terms summed in order, as Mitsuba accumulates them
    vals = (np.asarray(g, np.float32) * weight).reshape(RES, n)
    return np.cumsum(vals, axis=1, dtype=np.float32)[:, -1].astype(np.float64)


@functools.lru_cache(maxsize=64)
def tables(alpha: float, beckmann: bool, eta: float) -> tuple[np.ndarray, float]:
    """The external transmittance table ``t`` (``RES`` values) and the internal
    reflectance ``R`` of a coat (module docstring)."""
    mu = np.maximum(1e-6, np.linspace(0, 1, RES, dtype=np.float32))
    t = _quadrature(alpha, beckmann, eta, True)
    r = float(np.mean(_quadrature(alpha, beckmann, 1.0 / eta, False).astype(np.float32)
                      * mu) * 2.0)
    return t, r


def eval_pdf(m, nf: Array3f, wi: Array3f, wo: Array3f, keep_d=True,
             keep_g=True) -> tuple[Color3f, Float]:
    """``f(wi, wo) cos theta_o`` (the coat's part kept by ``keep_g``, the base's by
    ``keep_d``) and the density, about ``nf`` on the side of ``wi``."""
    alpha = dr.maximum(m.c_alpha, ALPHA_MIN)
    beck, visible = m.c_beckmann > 0, m.c_visible > 0
    ci, co = dr.dot(nf, wi), dr.dot(nf, wo)
    ok = (ci > 0) & (co > 0)
    h = dr.normalize(wi + wo)
    ch, ih, oh = dr.dot(nf, h), dr.dot(wi, h), dr.dot(wo, h)
    D = distribution(alpha, beck, ch, sin2(nf, h))
    F = fresnel_dielectric(ih, m.c_eta)[0]
    G = smith_g1(alpha, beck, ci, ih) * smith_g1(alpha, beck, co, oh)
    t_i = m.c_table.lookup(m.c_base, ci, ok)
    t_o = m.c_table.lookup(m.c_base, co, ok)
    v_s = m.c_spec * (F * D * G / (4.0 * ci))
    v_d = m.c_diffuse * (t_i * t_o * co / dr.pi)
    value = dr.select(keep_g, v_s, 0.0) + dr.select(keep_d, v_d, 0.0)
    p_s = _p_coat(m, t_i)
    p_vis = D * smith_g1_exact(alpha, beck, ci, ih) / (4.0 * ci)
    p_walter = D * ch / (4.0 * oh)
    pdf = p_s * dr.select(visible, p_vis, p_walter) + (1.0 - p_s) * co / dr.pi
    return dr.select(ok, value, 0.0), dr.select(ok & dr.isfinite(pdf), pdf, 0.0)


def _p_coat(m, t_i: Float) -> Float:
    a, b = (1.0 - t_i) * m.c_w, t_i * (1.0 - m.c_w)
    return a / dr.maximum(a + b, 1e-30)


def sample(m, nf: Array3f, wi: Array3f, u1: Float, u2: Array2f) -> Array3f:
    """A direction ``wo`` (module docstring); ``u1`` in [0, 1) chooses the coat."""
    alpha = dr.maximum(m.c_alpha, ALPHA_MIN)
    beck = m.c_beckmann > 0
    ci = dr.dot(nf, wi)
    coat = u1 < _p_coat(m, m.c_table.lookup(m.c_base, ci, ci > 0))
    h = dr.select(m.c_visible > 0, visible_normal(alpha, beck, nf, wi, u2),
                  _walter_normal(alpha, beck, nf, u2))
    wo_s = dr.fma(h, 2.0 * dr.dot(wi, h), -wi)
    return dr.select(coat, wo_s, from_frame(nf, square_to_cosine_hemisphere(u2)))


# ---- Host side: per-material rows ----

def rough_plastic_terms(c) -> tuple[float, float, float]:
    """``(a, b, c)`` of ``K = d c / (1 - (a d + b))`` for a textured base
    (rtref.materials.mitsuba_lobes.diffuse_terms), ``R`` in the place of ``Fdr``."""
    r = tables(float(c.alpha), c.distribution == "beckmann", float(c.eta))[1]
    return diffuse_terms(r, float(c.eta), c.nonlinear)


def rows(surfaces) -> tuple[dict[str, list], Table]:
    """The device rows of the rough plastic for ``surfaces`` (rtref.scene.description):
    ``name -> one value (float or RGB triple) per surface``, and the table of the rows
    that have the lobe (``c_base`` is each one's start in it)."""
    out: dict[str, list] = {name: [] for name in (
        "kc", "c_alpha", "c_beckmann", "c_visible", "c_eta", "c_diffuse", "c_spec", "c_w",
        "c_base")}
    table: list[np.ndarray] = []
    cache: dict[tuple, tuple[np.ndarray, float]] = {}
    for s in surfaces:
        c = s.rough_plastic if s.kc > 0 else None
        out["kc"].append(s.kc if c is not None else 0.0)
        out["c_alpha"].append(float(c.alpha) if c else 0.1)
        out["c_beckmann"].append(1.0 if c and c.distribution == "beckmann" else 0.0)
        out["c_visible"].append(1.0 if c is None or c.sample_visible else 0.0)
        out["c_eta"].append(float(c.eta) if c else 1.5)
        out["c_spec"].append(tuple(map(float, c.specular)) if c else (1.0, 1.0, 1.0))
        out["c_w"].append(c.sampling_weight if c else 0.5)
        # A row without the lobe reads the first table (never out of range; k_c = 0).
        out["c_base"].append(float(len(table) * RES) if c is not None else 0.0)
        if c is None:
            out["c_diffuse"].append((0.0, 0.0, 0.0))
            continue
        key = (float(c.alpha), c.distribution, float(c.eta))
        if key not in cache:
            cache[key] = tables(key[0], key[1] == "beckmann", key[2])
        t, r = cache[key]
        d = np.asarray(c.diffuse, np.float64)
        k = d / (1.0 - (d * r if c.nonlinear else r)) / (c.eta * c.eta)
        # a textured base is set at each hit, as a plastic's (mitsuba_lobes.rows)
        out["c_diffuse"].append((0.0, 0.0, 0.0) if c.textured else tuple(map(float, k)))
        table.append(t)
    return out, Table(np.concatenate(table) if table else np.zeros(RES))
