"""The sRGB transfer function of IEC 61966-2-1, exact, in both directions.

Encoded values are in [0, 1]; the knee is placed at ``0.04045 / 12.92`` on the linear
side so that encoding and decoding invert each other to rounding.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

# Rec. 709 / sRGB luminance weights, as in Mitsuba 3's ``luminance()`` (spectrum.h).
LUMINANCE = (0.212671, 0.715160, 0.072169)

__all__ = ["srgb_decode", "srgb_encode"]

_ENCODED_KNEE = 0.04045
_LINEAR_KNEE = _ENCODED_KNEE / 12.92


def _float_dtype(x: np.ndarray) -> type[np.floating]:
    """``float64`` stays ``float64``; everything else returns ``float32``."""
    return np.float64 if x.dtype == np.float64 else np.float32


def srgb_decode(encoded: npt.ArrayLike) -> np.ndarray:
    """sRGB-encoded values to linear ones (the sRGB EOTF).

    ``c / 12.92`` for ``c <= 0.04045``, else ``((c + 0.055) / 1.055) ** 2.4``. Maps
    [0, 1] onto [0, 1]; values outside are extended along the same two pieces.

    Parameters
    ----------
    encoded : array_like
        Encoded values, nominally in [0, 1] (an 8-bit value ``v`` is ``v / 255``).

    Returns
    -------
    numpy.ndarray
        Linear values, same shape; ``float64`` for ``float64`` input, else ``float32``.
    """
    c = np.asarray(encoded)
    dtype = _float_dtype(c)
    c = c.astype(np.float64)
    power = ((np.maximum(c, _ENCODED_KNEE) + 0.055) / 1.055) ** 2.4
    return np.where(c <= _ENCODED_KNEE, c / 12.92, power).astype(dtype)


def srgb_encode(linear: npt.ArrayLike) -> np.ndarray:
    """Linear values to sRGB-encoded ones in [0, 1] (the inverse of :func:`srgb_decode`).

    The input is first clamped to [0, 1] (NaN becomes 0), then ``12.92 * x`` for
    ``x <= 0.04045 / 12.92`` (= 0.0031308049, the standard's 0.0031308 made consistent
    with the decoding knee so the two functions invert each other exactly), else
    ``1.055 * x ** (1 / 2.4) - 0.055``.

    Parameters
    ----------
    linear : array_like
        Linear values (radiance after any exposure scaling).

    Returns
    -------
    numpy.ndarray
        Encoded values in [0, 1], same shape; ``float64`` for ``float64`` input, else
        ``float32``.
    """
    x = np.asarray(linear)
    dtype = _float_dtype(x)
    x = np.clip(np.nan_to_num(x.astype(np.float64), nan=0.0), 0.0, 1.0)
    # 1.055 * x**(1/2.4) - 0.055, arranged so that x = 1 gives exactly 1
    power = 1.0 + 1.055 * (x ** (1.0 / 2.4) - 1.0)
    return np.where(x <= _LINEAR_KNEE, 12.92 * x, power).astype(dtype)
