"""An environment map on the device: Mitsuba 3's ``envmap`` (``src/emitters/envmap.cpp``).

Radiance arriving from direction ``d`` (pointing away from the scene, world space):

- ``v = R^T d`` in the map's frame (``R`` the rotation of ``to_world``; +y is up);
- latitude-longitude coordinates ``u = atan2(v_x, -v_z) / 2 pi`` (wrapped to [0, 1)),
  ``w = acos(v_y) / pi``;
- bilinear between texels, periodic in ``u`` with texel ``i`` centred at ``u = (i + 1/2)
  / W``, clamped in ``w`` with row ``j`` *at* ``w = j / (H - 1)`` (row 0 the zenith);
- times ``scale``.

The texels are stored as Mitsuba stores them, a halo column on each side holding the
opposite edge, and the lookup repeats the arithmetic of Mitsuba's ``eval_spectrum`` and
Dr.Jit's bilinear texture, so the values agree to float rounding.

Sampling (rtref's own, not Mitsuba's bilinear ``Hierarchical2D``): the map is cut into
cells between neighbouring texel centres, ``W`` along ``u`` (the last wraps) by ``H - 1``
along ``w``. A cell's weight is the mean luminance of its four corner texels (the
bilinear luminance's mean over the cell) times its solid angle ``2 pi / W (cos theta_j -
cos theta_{j+1})``: proportional to luminance x sin(theta) in ``(u, w)``. A cell is
chosen from the marginal over rows and the conditional over the row's cells, and the
direction within it is uniform in ``u`` and ``cos theta``, so the density is constant in
solid angle over a cell: ``pdf = P(cell) / Omega(cell)``, finite at the poles. A cell
whose corners are all black carries no light and is never sampled. The cumulative
distributions are float32 device arrays, and :meth:`pdf` reads the same arrays as
:meth:`sample`, so the two agree exactly.

Every value (texels, distributions, rotation, scale) is an opaque device array; the map's
resolution is its structure (as an image texture's, :mod:`rtref.materials.texture`).
"""

from __future__ import annotations

import math

import numpy as np

from rtref.core.backend import (
    NUMPY_FLOAT,
    Array2f,
    Array3f,
    Color3f,
    Float,
    Matrix3f,
    UInt32,
    dr,
    from_numpy,
)
from rtref.materials.texture import LUMINANCE

__all__ = ["EnvironmentMap", "cell_weights", "check_envmap", "device_envmap"]

INV_TWO_PI = 0.5 / math.pi
INV_PI = 1.0 / math.pi
# Sampling proportional to luminance (False: uniform over the sphere, for the benchmark
# that measures what importance sampling gains).
IMPORTANCE = True


def _opaque(values) -> Float:
    x = from_numpy(Float, np.asarray(values, NUMPY_FLOAT))
    dr.make_opaque(x)
    return x


def check_envmap(m) -> None:
    """Refuse an environment map (:class:`rtref.scene.description.EnvironmentMap`) whose
    texels, scale or rotation have no meaning, with its location."""
    from rtref.scene.errors import SceneError

    what = f"environment map {m.file}" if m.file is not None else "environment map"
    loc = m.location if m.location.line else None
    px = np.asarray(m.pixels)
    if px.ndim != 3 or px.shape[2] != 3 or px.shape[0] < 3 or px.shape[1] < 2:
        raise SceneError(f"{what}: texels of shape {px.shape}, expected (H, W, 3) RGB "
                         "with H >= 3 rows and W >= 2 columns", loc)
    if not np.all(np.isfinite(px)) or np.any(px < 0):
        raise SceneError(f"{what}: texels from {float(np.nanmin(px)):g} to "
                         f"{float(np.nanmax(px)):g} (or not finite), expected every value "
                         "finite and >= 0 (radiance)", loc)
    if not (math.isfinite(m.scale) and m.scale >= 0):
        raise SceneError(f"{what}: scale {m.scale}, expected a finite number >= 0", loc)
    R = np.asarray(m.rotation, np.float64)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)) or \
            np.abs(R.T @ R - np.eye(3)).max() > 1e-5:
        raise SceneError(f"{what}: rotation {R.tolist()}, expected an orthogonal 3x3 "
                         "matrix (a rotation, no scaling or shear)", loc)


def device_envmap(background) -> EnvironmentMap | None:
    """The device map of a :class:`rtref.scene.description.Background` (checked by
    :func:`check_envmap`), None where it has none or it is black."""
    from rtref.scene.errors import SceneError

    m = background.envmap
    if m is None:
        return None
    check_envmap(m)
    if max(background.color) > 0:
        raise SceneError(f"a background colour {tuple(background.color)} and an "
                         "environment map: expected one of the two (an envmap's texels "
                         "hold all the light from the environment)",
                         m.location if m.location.line else None)
    if not background.emits:
        return None
    return EnvironmentMap(m.pixels, m.scale, m.rotation, IMPORTANCE)


def cell_weights(pixels: np.ndarray, importance: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Per cell ``(j, i)`` (``H - 1`` rows by ``W`` cells, see the module docstring): the
    sampling weight and the solid angle [sr] (float64). ``importance`` False: weights
    are the solid angles alone (uniform over the sphere), for comparisons."""
    H, W = pixels.shape[:2]
    lum = np.asarray(pixels, np.float64) @ np.asarray(LUMINANCE, np.float64)  # (H, W)
    corners = lum[:-1] + lum[1:]  # rows j and j + 1
    corners = (corners + np.roll(corners, -1, axis=1)) / 4.0  # columns i and i + 1
    cos_t = np.cos(np.pi * np.arange(H) / (H - 1))
    omega = np.repeat(((cos_t[:-1] - cos_t[1:]) * 2.0 * np.pi / W)[:, None], W, axis=1)
    return (corners * omega if importance else omega), omega


class EnvironmentMap:
    """The device form of a :class:`rtref.scene.description.EnvironmentMap` (module
    docstring): :meth:`eval`, :meth:`sample` and :meth:`pdf` of world directions."""

    def __init__(self, pixels: np.ndarray, scale: float, rotation, importance: bool = True):
        px = np.asarray(pixels, np.float32)
        H, W = px.shape[:2]
        self.width, self.height = W, H
        halo = np.concatenate([px[:, -1:], px, px[:, :1]], axis=1)  # (H, W + 2, 3)
        self.data = _opaque(halo.ravel())
        self.res = dr.opaque(Array2f, (float(W), float(H)))
        self.scale = dr.opaque(Float, float(scale))
        R = np.asarray(rotation, np.float64).reshape(3, 3)
        self.rotation = Matrix3f([[dr.opaque(Float, float(R[r, c])) for c in range(3)]
                                  for r in range(3)])
        self.to_local = Matrix3f([[dr.opaque(Float, float(R[c, r])) for c in range(3)]
                                  for r in range(3)])
        weights, omega = cell_weights(px, importance)
        rows = weights.sum(axis=1)
        total = rows.sum()
        # Host copy: the radiance integrated over the sphere, int L dOmega per channel
        # (each cell's mean corner radiance times its solid angle), for the photon budget.
        rgb = np.asarray(px, np.float64)
        mean = (rgb[:-1] + rgb[1:]) / 2.0
        mean = (mean + np.roll(mean, -1, axis=1)) / 2.0
        self.integral = (mean * omega[..., None]).sum(axis=(0, 1)) * float(scale)
        marginal = np.concatenate([[0.0], np.cumsum(rows)]) / (total if total > 0 else 1.0)
        marginal[-1] = 1.0
        cond = np.zeros((H - 1, W + 1))
        for j in range(H - 1):
            s = rows[j]
            w = weights[j] / s if s > 0 else np.full(W, 1.0 / W)
            cond[j, 1:] = np.cumsum(w)
            cond[j, -1] = 1.0
        self.marginal = _opaque(marginal)
        self.conditional = _opaque(cond.ravel())
        cos_t = np.cos(np.pi * np.arange(H) / (H - 1))
        self.cos_theta = _opaque(cos_t)
        # 1 / Omega per row of cells, from the float32 cosines the sampler uses.
        c32 = cos_t.astype(np.float32).astype(np.float64)
        self.inv_omega = _opaque(W / (2.0 * np.pi * (c32[:-1] - c32[1:])))

    # ---- Radiance ----

    def local(self, d: Array3f) -> Array3f:
        """World direction ``d`` in the map's frame, ``R^T d``, summed as Mitsuba's
        ``Transform * Vector``: column 0 times ``d_x``, then the others by fma."""
        m = self.to_local
        return Array3f(*(dr.fma(m[r][2], d.z, dr.fma(m[r][1], d.y, m[r][0] * d.x))
                         for r in range(3)))

    def uv(self, v: Array3f) -> Array2f:
        """Latitude-longitude coordinates of the local direction ``v`` (not wrapped)."""
        return Array2f(dr.atan2(v.x, -v.z) * INV_TWO_PI, dr.safe_acos(v.y) * INV_PI)

    def eval(self, d: Array3f, active=True) -> Color3f:
        """Radiance arriving from world direction ``d`` (unit), zero where not ``active``."""
        uv = self.uv(self.local(d))
        W, H = self.width, self.height
        u = uv.x - dr.floor(uv.x)
        w = dr.clip(uv.y, 0.0, 1.0)
        # Mitsuba's texture position over the W + 2 stored columns and H rows, then the
        # texture's own pixel coordinate, p = pos res - 1/2.
        # The sizes are literals as in Mitsuba, where Dr.Jit divides by a literal as a
        # product with its reciprocal (an opaque divisor rounds differently).
        Ws, Hf = float(W + 2), float(H)
        pos = Array2f(dr.fma(u, float(W), 1.0) / Ws, dr.fma(w, Hf - 1.0, 0.5) / Hf)
        p = dr.fma(pos, Array2f(Ws, Hf), -0.5)
        f = dr.floor(p)
        w1 = p - f
        w0 = 1.0 - w1
        xi, yi = dr.int32_array_t(Float)(f.x), dr.int32_array_t(Float)(f.y)
        x0 = UInt32(dr.clip(xi, 0, W + 1))
        x1 = UInt32(dr.clip(xi + 1, 0, W + 1))
        y0 = UInt32(dr.clip(yi, 0, H - 1))
        y1 = UInt32(dr.clip(yi + 1, 0, H - 1))

        def texel(x, y):
            return dr.gather(Color3f, self.data, y * (W + 2) + x, active)

        v00, v10, v01, v11 = texel(x0, y0), texel(x1, y0), texel(x0, y1), texel(x1, y1)
        # Corner by corner in Dr.Jit's order, each added with its weight by one fma.
        c = v00 * (w0.x * w0.y)
        c = dr.fma(v10, w1.x * w0.y, c)
        c = dr.fma(v01, w0.x * w1.y, c)
        c = dr.fma(v11, w1.x * w1.y, c)
        return dr.select(active, c * self.scale, 0.0)

    # ---- Sampling ----

    def sample(self, u: Array2f, active=True):
        """A world direction toward the environment, drawn from the cell distribution:
        ``(d, Le / pdf, pdf, Le)``, ``pdf`` per solid angle."""
        W, H = self.width, self.height
        j = dr.binary_search(1, H - 1, lambda k: dr.gather(Float, self.marginal, k) <= u.y) - 1
        m0 = dr.gather(Float, self.marginal, j)
        m1 = dr.gather(Float, self.marginal, j + 1)
        base = j * (W + 1)
        i = dr.binary_search(
            1, W, lambda k: dr.gather(Float, self.conditional, base + k) <= u.x) - 1
        c0 = dr.gather(Float, self.conditional, base + i)
        c1 = dr.gather(Float, self.conditional, base + i + 1)
        tx = dr.clip((u.x - c0) / (c1 - c0), 0.0, 1.0)
        ty = dr.clip((u.y - m0) / (m1 - m0), 0.0, 1.0)
        cos0 = dr.gather(Float, self.cos_theta, j)
        cos1 = dr.gather(Float, self.cos_theta, j + 1)
        cos_t = dr.fma(ty, cos1 - cos0, cos0)
        sin_t = dr.safe_sqrt(1.0 - cos_t * cos_t)
        uu = (Float(i) + 0.5 + tx) / self.res.x
        s, c = dr.sincos(2.0 * dr.pi * uu)
        local = Array3f(s * sin_t, cos_t, -c * sin_t)
        d = self.rotation @ local
        pdf = (m1 - m0) * (c1 - c0) * dr.gather(Float, self.inv_omega, j)
        ok = active & (pdf > 0)
        pdf = dr.select(ok, pdf, 0.0)
        Le = self.eval(d, ok)
        return d, dr.select(ok, Le / pdf, 0.0), pdf, Le

    def pdf(self, d: Array3f, active=True) -> Float:
        """Solid angle density with which :meth:`sample` draws world direction ``d``."""
        W, H = self.width, self.height
        uv = self.uv(self.local(d))
        x = dr.fma(uv.x, self.res.x, -0.5)
        x = x - self.res.x * dr.floor(x / self.res.x)
        i = UInt32(dr.clip(dr.floor(x), 0, W - 1))
        j = UInt32(dr.clip(dr.floor(uv.y * (self.res.y - 1.0)), 0, H - 2))
        m = (dr.gather(Float, self.marginal, j + 1, active)
             - dr.gather(Float, self.marginal, j, active))
        base = j * (W + 1) + i
        c = (dr.gather(Float, self.conditional, base + 1, active)
             - dr.gather(Float, self.conditional, base, active))
        return dr.select(active, m * c * dr.gather(Float, self.inv_omega, j, active), 0.0)
