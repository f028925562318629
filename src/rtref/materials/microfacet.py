"""Mitsuba 3's ``roughconductor`` (isotropic GGX and Beckmann microfacets) as a smooth lobe
of rtref's mixture (the formulas of Mitsuba 3's ``microfacet.h`` and ``roughconductor.cpp``;
the lobe's place in the mixture is :mod:`rtref.materials.bsdf`).

With ``c = cos theta_m`` of the microfacet normal ``m`` and roughness ``alpha``:

- ``D_ggx(m) = 1 / (pi alpha^2 ((1 - c^2) / alpha^2 + c^2)^2)``,
  ``D_beckmann(m) = exp(-(1 - c^2) / (alpha^2 c^2)) / (pi alpha^2 c^4)``, zero where
  ``D c <= 1e-20`` (as Mitsuba);
- Smith's ``G1(v, m)`` with ``t = alpha^2 (1 - v_z^2) / v_z^2``: GGX ``2 / (1 + sqrt(1 + t))``;
  Beckmann Mitsuba's rational fit in ``a = 1 / sqrt(t)`` (1 past ``a = 1.6``); 1 at normal
  incidence, 0 where ``v`` and ``m`` disagree on the side; ``G = G1(wi) G1(wo)``;
- ``f cos theta_o = specular F_c(wi.h, eta + i k) D(h) G / (4 cos theta_i)``, ``h`` the
  half vector, zero unless both directions lie above the surface.

Sampling draws visible normals (Mitsuba's default ``sample_visible``) by Mitsuba's
stretch / ``sample_visible_11`` / unstretch construction, then reflects ``wi``. Its
density is ``D(h) G1*(wi, h) / (4 cos theta_i)``, where ``G1*`` is the masking function
of the distribution the sampler draws from: for GGX that is Mitsuba's ``G1``; for
Beckmann the exact Smith function ``2 / (1 + erf(a) + exp(-a^2) / (a sqrt(pi)))``,
which Mitsuba's fit approximates within 0.35 %. rtref's density is the sampler's own
(Mitsuba's pdf uses the fit), so the estimator stays unbiased against the lobe's value.

Anisotropic lobes (Mitsuba's ``alpha_u`` along the shading frame's tangent ``s``,
``alpha_v`` along ``t = n x s``; ``aniso = (alpha_v, s)``, :func:`aniso`), with ``m`` and
``v`` in that frame: ``D_ggx = 1 / (pi au av ((m_x/au)^2 + (m_y/av)^2 + m_z^2)^2)``,
``D_beckmann = exp(-((m_x/au)^2 + (m_y/av)^2) / m_z^2) / (pi au av m_z^4)``; the masking
uses the projected roughness, ``t = ((au v_x)^2 + (av v_y)^2) / v_z^2`` in the same
``G1`` formulas; visible normals are stretched by ``(au, av)``. Where ``au = av`` these are
the isotropic formulas, which stay the code of scenes without an anisotropic lobe.
"""

from __future__ import annotations

from rtref.core.backend import Array2f, Array3f, Bool, Color3f, Float, dr
from rtref.geometry.sampling import coordinate_system
from rtref.materials.mitsuba_lobes import fresnel_conductor

INV_SQRT_PI = 0.5641895835477563
ALPHA_MIN = 1e-4  # Mitsuba clamps alpha to this


def distribution(alpha: Float, beckmann: Bool, c: Float, s2: Float | None = None) -> Float:
    """``D(m)`` for ``c = cos theta_m`` (module docstring) and ``s2 = sin^2 theta_m``
    (:func:`sin2`; None: ``1 - c^2``, which float32 rounds in steps of 1.2e-7, twelve
    times alpha^2 at alpha 1e-4: a near-smooth lobe's D is then a few coarse values)."""
    a2 = alpha * alpha
    c2 = c * c
    s2 = dr.maximum(1.0 - c2, 0.0) if s2 is None else s2
    d_beck = dr.exp(-s2 / (a2 * c2)) / (dr.pi * a2 * c2 * c2)
    t = s2 / a2 + c2
    d_ggx = dr.rcp(dr.pi * a2 * t * t)
    d = dr.select(beckmann, d_beck, d_ggx)
    return dr.select((d * c > 1e-20) & (c > 0), d, 0.0)


def sin2(n: Array3f, m: Array3f) -> Float:
    """``sin^2`` of the angle between unit vectors ``n`` and ``m``, ``|n x m|^2``: precise
    where they nearly agree (a microfacet normal of a near-smooth lobe)."""
    return dr.squared_norm(dr.cross(n, m))


def _tan_alpha2(alpha: Float, vz: Float) -> tuple[Float, Float]:
    xy = alpha * alpha * dr.maximum(1.0 - vz * vz, 0.0)
    return xy, xy / (vz * vz)


def smith_g1(alpha: Float, beckmann: Bool, vz: Float, vm: Float) -> Float:
    """Mitsuba's ``smith_g1`` for a direction of ``cos theta = vz`` and ``v.m = vm``."""
    xy, t = _tan_alpha2(alpha, vz)
    a = dr.rsqrt(t)
    g_beck = dr.select(a >= 1.6, 1.0, (3.535 * a + 2.181 * a * a)
                       / (1.0 + 2.276 * a + 2.577 * a * a))
    g_ggx = 2.0 / (1.0 + dr.sqrt(1.0 + t))
    g = dr.select(beckmann, g_beck, g_ggx)
    g = dr.select(xy == 0, 1.0, g)
    return dr.select(vm * vz <= 0, 0.0, g)


def smith_g1_exact(alpha: Float, beckmann: Bool, vz: Float, vm: Float) -> Float:
    """Smith's masking of the distribution the sampler draws from (module docstring):
    GGX's is Mitsuba's; Beckmann's ``2 / (1 + erf(a) + exp(-a^2) / (a sqrt(pi)))``."""
    xy, t = _tan_alpha2(alpha, vz)
    a = dr.rsqrt(t)
    g_beck = 2.0 / (1.0 + dr.erf(a) + dr.exp(-a * a) * INV_SQRT_PI / a)
    g_beck = dr.select(a > 9.0, 1.0, g_beck)  # Lambda < 1e-36 there
    g_ggx = 2.0 / (1.0 + dr.sqrt(1.0 + t))
    g = dr.select(beckmann, g_beck, g_ggx)
    g = dr.select(xy == 0, 1.0, g)
    return dr.select(vm * vz <= 0, 0.0, g)


def aniso(alpha_v, frame_s) -> tuple[Float, Array3f] | None:
    """What an anisotropic lobe needs besides ``alpha_u`` (module docstring): None in a
    scene without one (``alpha_v`` not gathered), else ``(alpha_v, s)``; ``s`` the hit's
    shading tangent that rtref.materials.shading sets."""
    if alpha_v is None:
        return None
    if frame_s is None:
        raise ValueError("an anisotropic microfacet lobe evaluated without the hit's "
                         "shading tangent (Material.frame_s, set by Shading.apply)")
    return alpha_v, frame_s


def to_local(s: Array3f, nf: Array3f, v: Array3f) -> Array3f:
    """``v`` in the frame ``(s, nf x s, nf)``."""
    return Array3f(dr.dot(v, s), dr.dot(v, dr.cross(nf, s)), dr.dot(v, nf))


def distribution_aniso(au: Float, av: Float, beckmann: Bool, m: Array3f) -> Float:
    """``D(m)`` of the anisotropic lobe, ``m`` in the shading frame (module docstring)."""
    c2 = m.z * m.z
    e = dr.square(m.x / au) + dr.square(m.y / av)
    d_beck = dr.exp(-e / c2) / (dr.pi * au * av * c2 * c2)
    d_ggx = dr.rcp(dr.pi * au * av * dr.square(e + c2))
    d = dr.select(beckmann, d_beck, d_ggx)
    return dr.select((d * m.z > 1e-20) & (m.z > 0), d, 0.0)


def smith_g1_aniso(au: Float, av: Float, beckmann: Bool, v: Array3f, vm: Float,
                   exact: bool = False) -> Float:
    """:func:`smith_g1` (or :func:`smith_g1_exact`) with the projected roughness, ``v`` in
    the shading frame (Mitsuba's anisotropic ``smith_g1``)."""
    xy = dr.square(au * v.x) + dr.square(av * v.y)
    t = xy / (v.z * v.z)
    a = dr.rsqrt(t)
    if exact:
        g_beck = 2.0 / (1.0 + dr.erf(a) + dr.exp(-a * a) * INV_SQRT_PI / a)
        g_beck = dr.select(a > 9.0, 1.0, g_beck)
    else:
        g_beck = dr.select(a >= 1.6, 1.0, (3.535 * a + 2.181 * a * a)
                           / (1.0 + 2.276 * a + 2.577 * a * a))
    g = dr.select(beckmann, g_beck, 2.0 / (1.0 + dr.sqrt(1.0 + t)))
    g = dr.select(xy == 0, 1.0, g)
    return dr.select(vm * v.z <= 0, 0.0, g)


def eval_pdf(alpha, beckmann, eta: Color3f, k: Color3f, spec: Color3f, nf: Array3f,
             wi: Array3f, wo: Array3f, aniso=None) -> tuple[Color3f, Float]:
    """``f(wi, wo) cos theta_o`` and the sampling density, about the normal ``nf``;
    ``aniso``: None, or ``(alpha_v, s)`` (``alpha`` is then ``alpha_u``)."""
    alpha = dr.maximum(alpha, ALPHA_MIN)
    ci, co = dr.dot(nf, wi), dr.dot(nf, wo)
    h = dr.normalize(wi + wo)
    ch, ih, oh = dr.dot(nf, h), dr.dot(wi, h), dr.dot(wo, h)
    if aniso is None:
        D = distribution(alpha, beckmann, ch, sin2(nf, h))
        G = smith_g1(alpha, beckmann, ci, ih) * smith_g1(alpha, beckmann, co, oh)
        G1_exact = smith_g1_exact(alpha, beckmann, ci, ih)
    else:
        av, s = dr.maximum(aniso[0], ALPHA_MIN), aniso[1]
        li, lo = to_local(s, nf, wi), to_local(s, nf, wo)
        D = distribution_aniso(alpha, av, beckmann, to_local(s, nf, h))
        G = smith_g1_aniso(alpha, av, beckmann, li, ih) * \
            smith_g1_aniso(alpha, av, beckmann, lo, oh)
        G1_exact = smith_g1_aniso(alpha, av, beckmann, li, ih, exact=True)
    ok = (ci > 0) & (co > 0) & (D != 0)
    F = fresnel_conductor(ih, eta, k)
    value = spec * F * (D * G / (4.0 * ci))
    pdf = D * G1_exact / (4.0 * ci)
    pdf_ok = ok & (ih > 0) & (oh > 0)
    return dr.select(ok, value, 0.0), dr.select(pdf_ok, pdf, 0.0)


def concentric_disk(u: Array2f) -> Array2f:
    """Shirley and Chiu's concentric map of the square to the unit disk, Mitsuba's
    ``square_to_uniform_disk_concentric`` (with Cline's less branching form)."""
    x, y = dr.fma(2.0, u.x, -1.0), dr.fma(2.0, u.y, -1.0)
    q13 = dr.abs(x) < dr.abs(y)
    r, rp = dr.select(q13, y, x), dr.select(q13, x, y)
    phi = 0.25 * dr.pi * rp / r
    phi = dr.select(q13, 0.5 * dr.pi - phi, phi)
    phi = dr.select((x == 0) & (y == 0), 0.0, phi)
    s, c = dr.sincos(phi)
    return Array2f(r * c, r * s)


def _visible_11(beckmann: Bool, cos_i: Float, u: Array2f, concentric: bool = False) -> Array2f:
    """Mitsuba's ``sample_visible_11``: a slope of the visible normals of the ``alpha = 1``
    distribution seen from ``cos_i``. GGX maps ``u`` to the disk in polar form, or by
    Mitsuba's own concentric map where ``concentric`` (the same distribution; a
    quadrature over ``u`` needs Mitsuba's map to give Mitsuba's sums)."""
    # GGX: a projection direction, the sample re-scaled (Heitz and d'Eon 2014).
    if concentric:
        p = concentric_disk(u)
        px, py = p.x, p.y
    else:
        r = dr.safe_sqrt(u.x)
        s_, c_ = dr.sincos(2.0 * dr.pi * u.y)
        px, py = r * c_, r * s_
    s = 0.5 * (1.0 + cos_i)
    py = dr.lerp(dr.safe_sqrt(1.0 - px * px), py, s)
    pz = dr.safe_sqrt(1.0 - px * px - py * py)
    sin_i = dr.safe_sqrt(1.0 - cos_i * cos_i)
    norm = dr.rcp(dr.fma(sin_i, py, cos_i * pz))
    ggx = Array2f(dr.fma(cos_i, py, -sin_i * pz) * norm, px * norm)
    # Beckmann: the slope CDF inverted numerically in erf's domain (Jakob 2014).
    tan_i = sin_i / cos_i
    cot_i = dr.rcp(tan_i)
    maxval = dr.erf(cot_i)
    ux = dr.clip(u.x, 1e-6, 1.0 - 1e-6)
    uy = dr.clip(u.y, 1e-6, 1.0 - 1e-6)
    x = maxval - (maxval + 1.0) * dr.erf(dr.sqrt(-dr.log(ux)))
    ux = ux * (1.0 + maxval + INV_SQRT_PI * tan_i * dr.exp(-cot_i * cot_i))
    for _ in range(3):
        slope = dr.erfinv(x)
        value = 1.0 + x + INV_SQRT_PI * tan_i * dr.exp(-slope * slope) - ux
        x = x - value / (1.0 - slope * tan_i)
    beck = Array2f(dr.erfinv(x), dr.erfinv(2.0 * uy - 1.0))
    return dr.select(beckmann, beck, ggx)


def sample(alpha, beckmann, nf: Array3f, wi: Array3f, u: Array2f, aniso=None) -> Array3f:
    """A direction ``wo``: ``wi`` reflected about a visible normal (module docstring)."""
    mw = visible_normal(dr.maximum(alpha, ALPHA_MIN), beckmann, nf, wi, u, aniso=aniso)
    return dr.fma(mw, 2.0 * dr.dot(wi, mw), -wi)


def visible_normal(alpha, beckmann, nf: Array3f, wi: Array3f, u: Array2f,
                   concentric: bool = False, aniso=None) -> Array3f:
    """A microfacet normal (world space, about ``nf``) drawn from the normals visible from
    ``wi`` (above ``nf``) by Mitsuba's stretch / ``sample_visible_11`` / unstretch;
    ``alpha`` already clamped (``concentric``: :func:`_visible_11`). ``aniso``: None, or
    ``(alpha_v, s)``, the stretch then ``(alpha, alpha_v)`` along ``(s, nf x s)``."""
    if aniso is None:
        au = av = alpha
        s, t = coordinate_system(nf)
    else:
        au, av, s = alpha, dr.maximum(aniso[0], ALPHA_MIN), aniso[1]
        t = dr.cross(nf, s)
    w = Array3f(dr.dot(wi, s), dr.dot(wi, t), dr.dot(wi, nf))
    wp = dr.normalize(Array3f(au * w.x, av * w.y, w.z))
    rxy = dr.sqrt(wp.x * wp.x + wp.y * wp.y)
    cos_p = dr.select(rxy > 0, wp.x / dr.maximum(rxy, 1e-30), 1.0)
    sin_p = dr.select(rxy > 0, wp.y / dr.maximum(rxy, 1e-30), 0.0)
    sl = _visible_11(beckmann, wp.z, u, concentric)
    sx = dr.fma(cos_p, sl.x, -sin_p * sl.y) * au
    sy = dr.fma(sin_p, sl.x, cos_p * sl.y) * av
    m = dr.normalize(Array3f(-sx, -sy, 1.0))
    return dr.fma(s, m.x, dr.fma(t, m.y, nf * m.z))


def anisotropic(surfaces) -> bool:
    """Whether a rough conductor or rough dielectric of ``surfaces`` is anisotropic."""
    return any((s.kg > 0 and s.rough is not None and s.rough.alpha_v is not None)
               or (s.kq > 0 and s.rough_dielectric is not None
                   and s.rough_dielectric.alpha_v is not None) for s in surfaces)


def rows(surfaces) -> dict[str, list]:
    """The device rows of the rough conductor for ``surfaces`` (rtref.scene.description):
    ``name -> one value (float or RGB triple) per surface``. ``g_alpha`` is ``alpha_u``;
    ``g_alpha_v`` only where some surface's lobe is anisotropic (else the kernels of the
    scene stay those of isotropic lobes)."""
    out: dict[str, list] = {name: [] for name in (
        "kg", "g_alpha", "g_beckmann", "g_eta", "g_k", "g_spec")}
    for s in surfaces:
        g = s.rough if s.kg > 0 else None
        out["kg"].append(s.kg if g is not None else 0.0)
        out["g_alpha"].append(float(g.alpha) if g else 0.1)
        out["g_beckmann"].append(1.0 if g and g.distribution == "beckmann" else 0.0)
        out["g_eta"].append(tuple(map(float, g.eta)) if g else (0.0, 0.0, 0.0))
        out["g_k"].append(tuple(map(float, g.k)) if g else (1.0, 1.0, 1.0))
        out["g_spec"].append(tuple(map(float, g.specular)) if g else (1.0, 1.0, 1.0))
    if any(s.kg > 0 and s.rough.alpha_v is not None for s in surfaces):
        out["g_alpha_v"] = [a if v is None else v for a, v in zip(
            out["g_alpha"], (s.rough.alpha_v if s.kg > 0 else None for s in surfaces),
            strict=True)]
    return out
