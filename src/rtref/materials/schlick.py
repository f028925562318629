"""Schlick's 1994 BRDF ("An Inexpensive BRDF Model for Physically-based Rendering",
Computer Graphics Forum 13(3)), the report's SchlickShader with the colour handling it
lacked (its 14.2.2).

``<surface model="schlick" roughness="r">`` replaces the mixture's diffuse lobe
``k_d C/pi`` by ``k_d`` times this BRDF; the other lobes keep their weights. With
``v = cos theta_i``, ``v' = cos theta_o``, ``t = cos theta_h`` (half vector to the normal)
and ``u = wi . h``::

    f = S(u) G(v) G(v') Z(t) / (4 pi v v')

    Z(t) = r / (1 + r t^2 - t^2)^2          Schlick's distribution (Z/pi is GGX, alpha^2 = r)
    G(v) = v / (k - k v + v)                Schlick's masking, k = sqrt(r) / 2
    S(u) = C + (1 - C) (1 - u)^5            Schlick's Fresnel, tinted by the colour C

The colour C is the normal-incidence reflectance: a surface takes its colour where light
arrives head-on and turns white at grazing angles, the interpolation the report's 14.2.2
describes. ``roughness`` r in (0, 1]: small is glossy.

Two departures from the paper, both because measured directional albedos of a white
surface exceeded 1 (``tests/test_bsdf.py``): the masking uses ``k = sqrt(r)/2``, the
value that matches Smith's masking for GGX (Karis 2013), not ``k = r`` (1.07 at 85
degrees for r = 0.05); and Schlick's diffuse return of masked light,
``(1 - G G') / pi``, is left out (up to 1.44). The model therefore loses energy at high
roughness, like every single-scattering microfacet model.

Sampling: with probability 1/2 a half vector from Z (``cos^2 theta_h = (1 - xi) /
(1 + (r - 1) xi)``, density ``Z(t) t / pi`` per solid angle of h, ``/ (4 |u|)`` per solid
angle of wo), else a cosine-weighted direction; the density is the mixture of the two.
"""

from __future__ import annotations

from rtref.core.backend import Array2f, Array3f, Color3f, Float, dr
from rtref.geometry.sampling import from_frame, square_to_cosine_hemisphere

INV_PI = 1.0 / dr.pi


def _G(v: Float, r: Float) -> Float:
    k = 0.5 * dr.sqrt(r)
    return v / dr.fma(k, 1.0 - v, v)


def _Z(t: Float, r: Float) -> Float:
    d = dr.fma(r - 1.0, t * t, 1.0)
    return r / (d * d)


def eval_cos(color: Color3f, r: Float, n: Array3f, wi: Array3f, wo: Array3f) -> Color3f:
    """``f(wi, wo) cos theta_o`` for ``n`` on the side of ``wi``; zero below."""
    v, vo = dr.dot(n, wi), dr.dot(n, wo)
    ok = (v > 0) & (vo > 0)
    h = dr.normalize(wi + wo)
    t, u = dr.dot(n, h), dr.maximum(dr.dot(wi, h), 0.0)
    gg = _G(v, r) * _G(vo, r)
    m = 1.0 - u
    m5 = m * m * m * m * m
    S = dr.fma(1.0 - color, m5, color)
    spec = gg * _Z(t, r) / (4.0 * dr.pi * dr.maximum(v, 1e-12) * dr.maximum(vo, 1e-12))
    f = S * spec
    return dr.select(ok, f * vo, 0.0)


def pdf(r: Float, n: Array3f, wi: Array3f, wo: Array3f) -> Float:
    v, vo = dr.dot(n, wi), dr.dot(n, wo)
    h = dr.normalize(wi + wo)
    t, u = dr.dot(n, h), dr.dot(wi, h)
    p_ggx = _Z(t, r) * t * INV_PI / (4.0 * dr.maximum(u, 1e-12))
    p = 0.5 * dr.select(u > 0, p_ggx, 0.0) + 0.5 * vo * INV_PI
    return dr.select((v > 0) & (vo > 0), p, 0.0)


def sample(r: Float, n: Array3f, wi: Array3f, pick_ggx, u2: Array2f) -> Array3f:
    """A direction ``wo`` (density :func:`pdf`); ``pick_ggx`` chooses the strategy."""
    cos2 = (1.0 - u2.x) / dr.fma(r - 1.0, u2.x, 1.0)
    ct = dr.safe_sqrt(cos2)
    st = dr.safe_sqrt(1.0 - cos2)
    s, c = dr.sincos(2.0 * dr.pi * u2.y)
    h = from_frame(n, Array3f(st * c, st * s, ct))
    wo_ggx = dr.fma(h, 2.0 * dr.dot(wi, h), -wi)
    wo_cos = from_frame(n, square_to_cosine_hemisphere(u2))
    return dr.select(pick_ggx, wo_ggx, wo_cos)
