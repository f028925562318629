"""Bump mapping: the shading normal of a height field on a surface, as Mitsuba 3 does it.

A ``<bumpmap>`` displaces the surface by ``h(u, v) = height * g(u, v)`` along its normal
(``g`` the texture's grey value, :meth:`ImageTexture.grey_grad`) without moving it; only
the shading normal changes (the report's section 7.2; Blinn, "Simulation of wrinkled
surfaces", SIGGRAPH 1978). The formula is that of Mitsuba 3's ``bumpmap`` BSDF
(``src/bsdfs/bumpmap.cpp``, ``BumpMap::frame``, unchanged from v3.7.1 to v3.9.1), so that
the converter's mapping to ``bumpmap`` (``scale = height``) is exact:

1. Perturbed tangents, dropping the ``h dn/du`` terms as Blinn and Mitsuba do (so a
   constant height changes nothing)::

       dp_du' = dp_du + n (dh/du - n . dp_du)
       dp_dv' = dp_dv + n (dh/dv - n . dp_dv)

2. ``n_s = normalize(dp_du' x dp_dv')``, negated if ``n . n_s < 0``: the orientation of
   the parameterisation (inward for rtref's sphere, see :func:`sphere_dpdu_dpdv`) does
   not matter, ``n_s`` is always on the side of ``n``.

3. (``flip_invalid_normals``, Mitsuba's default, after Schuessler et al. 2017) if the
   viewer direction ``wo`` is on different sides of the planes of ``n`` and ``n_s``
   (``(n . wo)(n_s . wo) <= 0``), ``n_s`` is mirrored about ``n``: ``2 (n . n_s) n - n_s``
   (Mitsuba's local ``(-x, -y, z)``), which puts ``wo`` on its side again.

Mitsuba then evaluates the nested BSDF in the frame of ``n_s`` and masks it where the
light direction ``wi`` is on different sides of the two planes (:func:`light_mask`),
and by default multiplies it by a shadowing term (:func:`shadow_terminator`,
``use_shadowing_function``) that the scene format does not have: the converter sets
``use_shadowing_function = false`` unless rtref adopts the term.

Sides. ``n`` is the *outward* normal: the height is along it (the scene format's "along
the normal"). Computing ``n_s`` from the outward normal and only then turning it toward
the viewer (:func:`rtref.materials.surface.facing`) shows a surface from its back with
the true displaced surface's normal ``-n_s``; this is Mitsuba's ``bumpmap`` wrapping a
``twosided`` BSDF (``twosided`` mirrors the directions in the perturbed frame, the same
as using ``-n_s``). After step 3, ``n_s . wo`` has the sign of ``n . wo``, so ``facing``
flips ``n_s`` exactly when it would flip ``n``.

UV derivatives. The ``*_dpdu_dpdv`` functions give ``dp/du`` and ``dp/dv`` in a shape's
local frame for the scene format's UVs; the shape code rotates them to world space
(``R dp``). The bump normal does not depend on the parameterisation beyond its local
linear part (``dp'`` transforms like ``dp`` under a change of UV, so the cross product
only scales), which is why matching Mitsuba needs the same surface point, texture value
and gradient, not the same UV formulas.
"""

from __future__ import annotations

from rtref.core.backend import Array2f, Array3f, Bool, Float, dr
from rtref.geometry.derivatives import (  # noqa: F401 - re-exported
    cylinder_dpdu_dpdv,
    plane_dpdu_dpdv,
    sphere_dpdu_dpdv,
)
from rtref.materials.texture import ImageTexture

__all__ = [
    "bump_normal", "cylinder_dpdu_dpdv", "light_mask", "normal_map_normal",
    "plane_dpdu_dpdv", "shading_normal", "shadow_terminator", "sphere_dpdu_dpdv",
]

TWO_PI = 2.0 * dr.pi


# ---- Shading normal ----


def bump_normal(n: Array3f, dp_du: Array3f, dp_dv: Array3f, dh_duv: Array2f,
                wo: Array3f | None = None) -> Array3f:
    """The bump-mapped shading normal (steps 1-3 of the module docstring).

    Parameters
    ----------
    n : unit outward geometric normal (world).
    dp_du, dp_dv : surface derivatives [scene units per unit u, v] (world), of the same
        parameterisation as ``dh_duv``.
    dh_duv : ``(dh/du, dh/dv)``, the height gradient [scene units per unit u, v], i.e.
        ``height * texture.grey_grad(uv)``.
    wo : unit direction toward the viewer (Mitsuba's ``si.wi``), or None to skip step 3.

    Returns
    -------
    Unit ``n_s`` with ``n . n_s >= 0``. Where ``dp_du' x dp_dv'`` vanishes (the exact pole
    of a sphere with ``dh/du = 0``, where Mitsuba's result is NaN) it is ``n``.
    """
    # dp_du' = t_u + n dh/du with t_u = dp_du - n (n . dp_du), likewise for v; their cross
    # product expanded, without the n x n term: zero exactly, but computed as the
    # difference of two products of size height^2 it cancelled catastrophically (bump
    # height 1e6: float32 vs float64 error 9.6e-4 and 249 flipped pixels before, see
    # rtref.robustness.hard_cases "bump-huge").
    tu = dr.fma(n, -dr.dot(n, dp_du), dp_du)
    tv = dr.fma(n, -dr.dot(n, dp_dv), dp_dv)
    c = dr.cross(tu, tv) + dh_duv.y * dr.cross(tu, n) + dh_duv.x * dr.cross(n, tv)
    len2 = dr.squared_norm(c)
    ns = dr.select(len2 > 0, c * dr.rsqrt(len2), n)
    ns = dr.select(dr.dot(n, ns) < 0, -ns, ns)
    if wo is None:
        return ns
    cos_n = dr.dot(n, ns)
    flip = dr.dot(n, wo) * dr.dot(ns, wo) <= 0
    return dr.select(flip, dr.fma(n, 2.0 * cos_n, -ns), ns)


def shading_normal(texture: ImageTexture, height: Float | float, uv: Array2f, n: Array3f,
                   dp_du: Array3f, dp_dv: Array3f, wo: Array3f | None = None,
                   active: Bool | bool = True) -> Array3f:
    """:func:`bump_normal` with ``dh/duv = height * dg/duv`` from a (grey) texture.

    ``height`` is the ``<bumpmap>``'s height [scene units per unit grey value] (an
    opaque ``Float``, so that changing it reuses the kernel); ``uv`` the surface
    coordinates of the hit. Inactive lanes get ``n``.
    """
    grad = texture.grey_grad(uv, active) * height
    return dr.select(active, bump_normal(n, dp_du, dp_dv, grad, wo), n)


def normal_map_normal(texture: ImageTexture, uv: Array2f, n: Array3f, dp_du: Array3f,
                      wo: Array3f, active: Bool | bool = True) -> Array3f:
    """The shading normal of Mitsuba 3's ``normalmap`` (``src/bsdfs/normalmap.cpp``,
    ``NormalMap::frame``, v3.9.1).

    ``(x, y, z) = 2 rgb - 1`` of the texture at ``uv`` (not normalised first) are
    coordinates in the hit's shading frame ``(s, t, n)``: ``n`` the shading normal
    (geometric, or a mesh's interpolated one: Mitsuba's ``si.sh_frame.n``),
    ``s = normalize(dp_du - n (n . dp_du))`` (where ``dp_du = 0``, the first axis of
    the Duff et al. basis of ``n``, as Mitsuba's ``coordinate_system``), ``t = n x s``
    (``Interaction::initialize_sh_frame``). Where the viewer direction ``wo`` and
    ``x s + y t + z n`` are on different sides of the plane of ``n``
    (``cos_theta(wi) * dot(wi, n') <= 0``), Mitsuba's ``flip_invalid_normals`` (its
    default) takes ``(-x, -y, z)``; the result is normalised. A texel with ``z <= 0``
    (blue <= 1/2) would put the normal below the surface, where the flip no longer puts
    ``wo`` on its side: the reader refuses such images. Inactive lanes get ``n``.
    """
    c = texture.lookup(uv, active)
    x, y, z = (dr.fma(c[k], 2.0, -1.0) for k in range(3))
    s = dr.fma(n, -dr.dot(n, dp_du), dp_du)
    len2 = dr.squared_norm(s)
    sgn = dr.copysign(1.0, n.z)
    a = -1.0 / (sgn + n.z)
    b = n.x * n.y * a
    basis = Array3f(1.0 + sgn * n.x * n.x * a, sgn * b, -sgn * n.x)
    s = dr.select(len2 > 0, s * dr.rsqrt(len2), basis)
    t = dr.cross(n, s)
    tangential = dr.fma(s, x, t * y)
    flip = dr.dot(n, wo) * (dr.dot(tangential, wo) + z * dr.dot(n, wo)) <= 0
    ns = dr.normalize(dr.fma(n, z, dr.select(flip, -tangential, tangential)))
    return dr.select(active, ns, n)


def light_mask(n: Array3f, ns: Array3f, wi: Array3f) -> Bool:
    """Whether light from unit direction ``wi`` may be scattered: ``(n . wi)(n_s . wi) > 0``.

    Mitsuba's ``bumpmap`` eval and pdf (``cos_theta(wo) * cos_theta(perturbed_wo) > 0``):
    a direction on different sides of the geometric and the shading plane would leak
    light through the surface. Either sign of ``n`` gives the same answer.
    """
    return dr.dot(n, wi) * dr.dot(ns, wi) > 0


def _tan2(cos_theta: Float) -> Float:
    c2 = cos_theta * cos_theta
    return dr.maximum(1.0 - c2, 0.0) / c2


def shadow_terminator(n: Array3f, ns: Array3f, wi: Array3f) -> Float:
    """Mitsuba's optional bump shadowing factor (``use_shadowing_function``, default on).

    ``G = 2 / (1 + sqrt(1 + alpha^2 tan^2 theta_i))`` with
    ``alpha^2 = min(tan^2(theta_s) / 8, 1)``, ``theta_s`` the angle between ``n`` and
    ``n_s``, ``theta_i`` between ``n`` and the light direction ``wi`` (Estevez et al.,
    "A microfacet-based shadowing function to solve the bump terminator problem", Ray
    Tracing Gems, 2019; ``src/bsdfs/normalmap_helpers.h``). Not in the scene format;
    provided so that a test or an option can match Mitsuba's default.
    """
    alpha2 = dr.minimum(0.125 * _tan2(dr.dot(n, ns)), 1.0)
    return 2.0 / (1.0 + dr.sqrt(1.0 + alpha2 * _tan2(dr.dot(n, wi))))


# ---- dp/du, dp/dv of each shape's UV (local frame) ----
