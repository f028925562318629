"""Surface derivatives ``dp/du``, ``dp/dv`` of each shape's UV parameterisation.

In the primitive's local frame (the shapes rotate them to world space); bump mapping
tilts the normal along them (:mod:`rtref.materials.bump`). Also the faces of a cylinder.
"""

from __future__ import annotations

from rtref.core.backend import Array3f, Float, UInt32, dr

TWO_PI = 2.0 * dr.pi

# Faces of a cylinder.
SIDE, TOP, BOTTOM = 0, 1, 2


def sphere_dpdu_dpdv(p: Array3f, r: Float | float) -> tuple[Array3f, Array3f]:
    """``dp/du``, ``dp/dv`` for the sphere's ``u = phi / (2 pi)``, ``v = theta / pi``.

    With ``p = r (sin theta cos phi, sin theta sin phi, cos theta)`` and
    ``rho = sqrt(x^2 + y^2)``::

        dp/du = 2 pi (-y, x, 0)
        dp/dv = pi (z x / rho, z y / rho, -rho)

    [scene units per unit u, v]. ``dp/du x dp/dv = -2 pi^2 rho p`` points
    *inward*; :func:`bump_normal` does not care.

    Poles (``rho = 0``, exactly on the z axis): ``dp/du = 0`` and ``dp/dv`` is set to
    ``pi r (1, 0, 0)``, the limit at the north pole along ``phi = 0`` (``atan2(0, 0) = 0``),
    at both poles. This is what Mitsuba 3's ``sphere`` does (``src/shapes/sphere.cpp``,
    ``compute_surface_interaction``: ``dp_du = 2 pi (-y, x, 0)``, ``dp_dv = pi (1, 0, 0)`` in
    its unit local sphere where ``rd == 0``, then ``to_world``). Mitsuba's sphere has the
    same UVs as rtref's (``dir_to_sph``: ``theta = acos(z)`` from +z, ``phi = atan2(y, x)``
    wrapped to [0, 2 pi)), so a Mitsuba sphere with ``to_world = T(position) R S(r)`` has
    the same ``uv``, ``dp_du`` and ``dp_dv`` as rtref's rotated by ``R``.
    """
    rho2 = dr.fma(p.x, p.x, p.y * p.y)
    inv_rho = dr.rsqrt(rho2)
    dp_du = TWO_PI * Array3f(-p.y, p.x, 0.0)
    dp_dv = dr.pi * Array3f(p.z * p.x * inv_rho, p.z * p.y * inv_rho, -rho2 * inv_rho)
    pole = rho2 == 0
    return dp_du, dr.select(pole, Array3f(dr.pi * r, 0.0, 0.0), dp_dv)


def plane_dpdu_dpdv(p: Array3f) -> tuple[Array3f, Array3f]:
    """``dp/du = (1, 0, 0)``, ``dp/dv = (0, 1, 0)`` for the plane's ``u = x``, ``v = y``.

    ``dp/du x dp/dv = +z``, the plane's normal. ``p`` only sets the array width.
    """
    zero = dr.zeros(Float, dr.width(p))
    return Array3f(zero + 1.0, zero, zero), Array3f(zero, zero + 1.0, zero)


def cylinder_dpdu_dpdv(p: Array3f, r: Float | float, h: Float | float,
                       face: UInt32) -> tuple[Array3f, Array3f]:
    """``dp/du``, ``dp/dv`` for the cylinder's side and caps.

    Side (``u = phi / (2 pi)``, ``v = z / h + 1/2``)::

        dp/du = 2 pi (-y, x, 0),        dp/dv = (0, 0, h)

    (outward cross product), as Mitsuba's ``cylinder`` (its local z runs over [0, 1],
    the same v). Caps (``u = x / (2 r) + 1/2``, ``v = y / (2 r) + 1/2``, ``face`` TOP or
    BOTTOM, above)::

        dp/du = (2 r, 0, 0),            dp/dv = (0, 2 r, 0)

    on both caps (so the cross product is +z, inward on the bottom cap). Mitsuba's
    ``disk`` has polar UVs instead; see :mod:`rtref.materials.texture` for the converter.
    """
    side = face == SIDE
    zero = dr.zeros(Float, dr.width(p))
    d = 2.0 * (zero + r)
    side_du = TWO_PI * Array3f(-p.y, p.x, zero)
    side_dv = Array3f(zero, zero, zero + h)
    return (dr.select(side, side_du, Array3f(d, zero, zero)),
            dr.select(side, side_dv, Array3f(zero, d, zero)))
