"""Image textures on a surface's UV: bilinear, repeated, evaluated in Dr.Jit kernels.

An :class:`ImageTexture` is the device-side form of an :class:`~rtref.scene.ImageMap`
(``<texture>``) or :class:`~rtref.scene.BumpMap` (``<bumpmap>``) of
``shared/spec/scene-format.md``:

* texture coordinates ``(s, t) = (u * scalex + offsetx, v * scaley + offsety)``;
* repeat wrapping in both directions, bilinear interpolation between texel centres;
* ``t = 0`` at the image's *bottom* row (the pixel array has row 0 at the top).

With ``filter="nearest"`` (not in the scene format; Mitsuba's ``bitmap`` with
``filter_type="nearest"`` and its ``checkerboard``) a lookup returns texel
``(floor(s W) mod W, floor(t H) mod H)`` (column, row from the bottom), the texel whose
square contains the point, as Mitsuba's ``dr::Texture`` does (``floor2int(uv * res)``,
wrapped); its grey gradient is zero, as Mitsuba's ``eval_1_grad`` returns for it. In
Mitsuba's ``v = 1 - t`` a texel covers ``[k, k + 1)`` of ``v H`` and here ``(k, k + 1]``:
the two differ on texel edges only, a set of zero area where the two renderers' hit
points already differ by rounding.

Texel centres. Texel ``(i, j)`` (row ``i`` from the top of an ``H x W`` image, column
``j`` from the left) is centred at::

    s = (j + 0.5) / W,        t = 1 - (i + 0.5) / H

so ``(s, t) = (0.5/W, 0.5/H)`` returns the bottom-left texel (to rounding), a lookup
midway between two centres returns their mean. This is what Mitsuba 3's ``bitmap``
texture does (``src/textures/bitmap.cpp``, ``bilinear_weights``: pixel coordinate
``uv * res - 0.5``), given Mitsuba's own vertical convention.

Mapping to Mitsuba. Mitsuba's ``bitmap`` puts ``v = 0`` at the image's *top* row (the
first row of its data), rtref puts ``t = 0`` at the bottom. The same image data therefore
gives the same values when Mitsuba's texture coordinate is ``(s, 1 - t)``; as a ``to_uv``
transform acting on rtref's ``(u, v)``::

    to_uv = [[scalex,       0, offsetx    ],
             [     0, -scaley, 1 - offsety],
             [     0,       0, 1          ]]

composed (on the right) with whatever affine map takes the Mitsuba shape's own ``uv`` to
rtref's ``(u, v)``: the identity for ``sphere`` and for the side of ``cylinder`` (same
formulas), ``u = S (2 u_m - 1)`` and likewise ``v`` for a ``rectangle`` scaled by ``S``
standing in for rtref's plane. Mitsuba's ``disk`` has polar UVs, which no affine ``to_uv``
turns into rtref's cap UVs: a textured cap needs a mesh with per-vertex UVs (exact, as the
cap UVs are affine in x, y; a ``rectangle`` of half-size r has exactly the cap's uv, which
the tests use). Pass ``raw: True`` and the linear pixels as ``data`` so that
Mitsuba applies no colour transform of its own, and ``accel: False`` on CUDA (hardware
texture units round the bilinear weights to 8 bits; rtref never uses them).

Grey values (bump maps). ``g`` is the Rec. 709 luminance
``0.212671 R + 0.715160 G + 0.072169 B`` of the linear pixel, the coefficients of
Mitsuba's ``luminance()`` that its ``bitmap.eval_1`` / ``eval_1_grad`` use on a 3-channel
texture, so that a colour bump image gives the same heights in both renderers. For a grey
image (R = G = B) it is that value. A bump texture stores ``g`` only (one channel, a
quarter of the memory traffic of RGB).
"""

from __future__ import annotations

import numpy as np

from rtref.core.backend import NUMPY_FLOAT, Array2f, Bool, Color3f, Float, TensorXf, UInt32, dr
from rtref.io.srgb import LUMINANCE
from rtref.scene.surface import BumpMap, ImageMap
from rtref.scene.textured import GreyMap

__all__ = ["LUMINANCE", "ImageTexture", "as_rgb"]



def as_rgb(pixels: np.ndarray) -> np.ndarray:
    """Linear pixels of shape (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) as (H, W, 3).

    Grey is repeated into three channels; a fourth channel (alpha) is ignored, as the
    scene format has no transparency. Values are not decoded: they must already be
    linear floats (the scene reader decodes sRGB files, :func:`rtref.io.images.read_image`).

    Raises
    ------
    ValueError
        For another shape, an empty image, integer data (encoded, not linear) or values
        that are not finite.
    """
    a = np.asarray(pixels)
    if not np.issubdtype(a.dtype, np.floating):
        raise ValueError(f"texture pixels have dtype {a.dtype}, expected linear floats "
                         "(decode 8- or 16-bit data with rtref.io.images.srgb_decode)")
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] not in (1, 3, 4) or 0 in a.shape:
        raise ValueError(f"texture pixels have shape {np.shape(pixels)}, expected (H, W), "
                         "(H, W, 1), (H, W, 3) or (H, W, 4)")
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    a = a[..., :3].astype(np.float32)
    if not np.all(np.isfinite(a)):
        raise ValueError("texture pixels contain NaN or infinite values")
    return a


class ImageTexture:
    """A repeated, bilinearly filtered image on UV, evaluated on the device.

    Parameters
    ----------
    pixels : numpy.ndarray
        Linear RGB (see :func:`as_rgb` for accepted shapes), row 0 = the image's top.
    scale, offset : (float, float)
        ``(scalex, scaley)`` and ``(offsetx, offsety)`` of ``(s, t) = uv * scale +
        offset``. Kept as opaque Dr.Jit values so that a change reuses the kernel.
    grey : bool
        A bump map: store the luminance ``g`` only. :meth:`lookup` then returns
        ``(g, g, g)``.
    filter : str
        ``"bilinear"`` or ``"nearest"`` (module docstring).

    Notes
    -----
    The texture holds the rows bottom-up, so that texel row ``k`` is centred at
    ``t = (k + 0.5) / H``. A lookup gathers the four texels around the point from a
    flat Dr.Jit array, ``4 C`` gathers for ``C`` stored channels; a colour image whose
    three channels are equal everywhere (a grey PNG, the chequerboard) is stored as one
    channel and looked up as ``(g, g, g)``, the same values at a third of the gathers
    and memory. Values can be made differentiable (:meth:`set_tensor` with a
    grad-enabled tensor, stored as given).

    Why not Dr.Jit's ``Texture2f``: it gives the same values (``tests/test_textures.py``
    compares the two) but pads three channels to four and wraps each of the four corners
    by integer division, 142 IR operations a lookup against about 60 here; a textured,
    bump-mapped sphere cost 1.8-2.1 times a plain one with it (the goal is <= 1.5,
    ``benchmarks/texture_cost.py``).
    """

    def __init__(self, pixels: np.ndarray, scale: tuple[float, float] = (1.0, 1.0),
                 offset: tuple[float, float] = (0.0, 0.0), grey: bool = False,
                 filter: str = "bilinear"):
        if filter not in ("bilinear", "nearest"):
            raise ValueError(f"texture filter {filter!r}, expected 'bilinear' or 'nearest'")
        self.nearest = filter == "nearest"
        rgb = as_rgb(pixels)
        self.height_px, self.width_px = rgb.shape[:2]
        self.is_grey = grey
        if grey:
            # float64 sum, then rounded once: the same g wherever it is computed.
            data = (rgb.astype(np.float64) @ np.array(LUMINANCE))[..., None]
        elif np.array_equal(rgb[..., 0], rgb[..., 1]) and np.array_equal(rgb[..., 0],
                                                                           rgb[..., 2]):
            data = rgb[..., :1]  # equal channels: one is enough
        else:
            data = rgb
        self._store(TensorXf(np.ascontiguousarray(np.flipud(data), dtype=NUMPY_FLOAT)))
        self.scale = Array2f(dr.opaque(Float, scale[0]), dr.opaque(Float, scale[1]))
        self.offset = Array2f(dr.opaque(Float, offset[0]), dr.opaque(Float, offset[1]))
        self.resolution = dr.opaque(Array2f, (float(self.width_px), float(self.height_px)))

    def _store(self, tensor: TensorXf) -> None:
        self._tensor = tensor
        self.channels = tensor.shape[2]

    @classmethod
    def from_map(cls, image_map: ImageMap) -> ImageTexture:
        """The texture of a ``<texture>`` (RGB), or of a ``<bumpmap>`` or a
        :class:`~rtref.scene.textured.GreyMap` (grey, see module)."""
        return cls(image_map.pixels, image_map.scale, image_map.offset,
                   grey=isinstance(image_map, BumpMap | GreyMap),
                   filter=getattr(image_map, "filter", "bilinear"))

    # ---- Values ----

    @property
    def tensor(self) -> TensorXf:
        """The texels, shape (H, W, C), rows bottom-up: C = 1 for a bump map, else 3
        (channels stored once are repeated)."""
        if self.channels == 1 and not self.is_grey:
            return TensorXf(np.repeat(np.asarray(self._tensor), 3, axis=2))
        return self._tensor

    def set_tensor(self, tensor: TensorXf) -> None:
        """Replace the texels (the layout of :attr:`tensor`), e.g. by a grad-enabled
        copy; stored as given (three channels of a colour image stay three)."""
        expected = (self.height_px, self.width_px, 1 if self.is_grey else 3)
        if tuple(tensor.shape) != expected:
            raise ValueError(f"texture data of shape {tuple(tensor.shape)}, expected "
                             f"{expected}")
        self._store(tensor)

    def st(self, uv: Array2f) -> Array2f:
        """Texture coordinates ``(s, t) = (u scalex + offsetx, v scaley + offsety)``."""
        return dr.fma(uv, self.scale, self.offset)

    # ---- Lookups ----

    def _fetch(self, uv: Array2f, active: Bool | bool):
        """The four texels around ``uv`` (``f00, f10, f01, f11``, first index along s,
        each a list of C channel values) and the bilinear weights ``w0, w1`` (along s
        in ``x``, along t in ``y``), with repeat wrapping; see :meth:`grey_grad`."""
        W, H = self.width_px, self.height_px
        p = dr.fma(self.st(uv), self.resolution, -0.5)  # pixel coordinate
        f = dr.floor(p)
        w1 = p - f
        w0 = 1.0 - w1
        x0, y0 = _wrap(f.x, W), _wrap(f.y, H)
        x1 = dr.select(x0 == W - 1, 0, x0 + 1)
        y1 = dr.select(y0 == H - 1, 0, y0 + 1)
        C = self.channels
        data = self._tensor.array

        def texel(x: UInt32, y: UInt32) -> list[Float]:
            i = (y * W + x) * C
            return [dr.gather(Float, data, i + c, active) for c in range(C)]

        return (texel(x0, y0), texel(x1, y0), texel(x0, y1), texel(x1, y1)), w0, w1

    def _nearest(self, uv: Array2f, active: Bool | bool) -> list[Float]:
        """The C channel values of the texel containing ``uv`` (repeat wrapping)."""
        W, H, C = self.width_px, self.height_px, self.channels
        f = dr.floor(self.st(uv) * self.resolution)
        i = (_wrap(f.y, H) * W + _wrap(f.x, W)) * C
        return [dr.gather(Float, self._tensor.array, i + c, active) for c in range(C)]

    def lookup(self, uv: Array2f, active: Bool | bool = True) -> Color3f:
        """Linear RGB at surface coordinates ``uv``: bilinear between texel centres (or
        the nearest texel), repeated; zero where ``active`` is false."""
        if self.nearest:
            c = self._nearest(uv, active)
            return Color3f(c[0], c[0], c[0]) if self.channels == 1 else Color3f(*c)
        (f00, f10, f01, f11), w0, w1 = self._fetch(uv, active)
        # per channel: rows t0 and t1 interpolated along s, then the two along t
        c = [dr.fma(w0.y, dr.fma(w0.x, v00, w1.x * v10), w1.y * dr.fma(w0.x, v01, w1.x * v11))
             for v00, v10, v01, v11 in zip(f00, f10, f01, f11, strict=True)]
        if self.channels == 1:
            return Color3f(c[0], c[0], c[0])
        return Color3f(c[0], c[1], c[2])

    def grey(self, uv: Array2f, active: Bool | bool = True) -> Float:
        """The grey value ``g`` at ``uv``: luminance of the bilinear RGB (which equals
        the bilinear interpolation of the texels' luminances, both being linear)."""
        c = self.lookup(uv, active)
        if self.is_grey:
            return Float(c[0])
        return _luminance(c)

    def grey_grad(self, uv: Array2f, active: Bool | bool = True) -> Array2f:
        """``(dg/du, dg/dv)``, the gradient of the bilinear grey value in surface UV.

        With the pixel coordinate ``p = (s W - 1/2, t H - 1/2)``, the four texels around
        it ``f00, f10, f01, f11`` (first index along s) and the weights
        ``w1 = p - floor(p)``, ``w0 = 1 - w1``, the bilinear interpolant has::

            dg/ds = W (w0_t (f10 - f00) + w1_t (f11 - f01))
            dg/dt = H (w0_s (f01 - f00) + w1_s (f11 - f10))

        and by the chain rule ``dg/du = scalex dg/ds``, ``dg/dv = scaley dg/dt``. This is
        Mitsuba 3's ``bitmap.eval_1_grad`` (``src/textures/bitmap.cpp``) in rtref's
        ``t``; exactly on a texel edge it is the one-sided derivative of the cell above.
        Units: grey value per unit of u (resp. v).
        """
        if self.nearest:  # piecewise constant: zero inside texels, as Mitsuba's
            return Array2f(0.0, 0.0)
        texels, w0, w1 = self._fetch(uv, active)
        if self.is_grey:
            f00, f10, f01, f11 = (c[0] for c in texels)
        else:  # the luminance of RGB, also where equal channels are stored once
            f00, f10, f01, f11 = (_luminance(c * 3 if len(c) == 1 else c) for c in texels)
        dg_ds = dr.fma(w0.y, f10 - f00, w1.y * (f11 - f01))
        dg_dt = dr.fma(w0.x, f01 - f00, w1.x * (f11 - f10))
        grad = Array2f(dg_ds, dg_dt) * self.resolution * self.scale
        return dr.select(active, grad, 0.0)


def _luminance(c) -> Float:
    return dr.fma(c[0], LUMINANCE[0], dr.fma(c[1], LUMINANCE[1], c[2] * LUMINANCE[2]))


def _wrap(x: Float, n: int) -> UInt32:
    """The integer-valued ``x`` modulo ``n`` (repeat wrapping of a texel index), as an
    index in ``[0, n)``: ``x - n floor(x / n)`` in floating point, exact while ``|x| <
    2^24`` once corrected by one period where the quotient rounded across an integer.
    Further out (a pixel coordinate that has lost its fraction) and for NaN it is still
    a valid index."""
    r = dr.fma(dr.floor(x * (1.0 / n)), -n, x)
    r = dr.select(r < 0, r + n, dr.select(r >= n, r - n, r))
    return UInt32(dr.select(r > 0, dr.minimum(r, n - 1), 0))
