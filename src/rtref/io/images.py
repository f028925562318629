"""Reading and writing images: linear float32 RGB in memory, EXR or 8-bit sRGB on disk.

In memory an image is a ``numpy`` array of shape ``(H, W, 3)``, ``float32``, linear RGB,
row 0 at the top; writers accept anything ``numpy.asarray`` converts (Dr.Jit tensors
too). EXR holds linear values as they are. PNG, JPEG and the other formats Pillow reads
are taken to be sRGB-encoded and decoded with the exact sRGB transfer function of
IEC 61966-2-1; embedded ICC profiles, gAMA chunks and EXIF orientation are ignored.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import numpy.typing as npt
import OpenEXR
from PIL import Image, UnidentifiedImageError

from rtref.io.atomic import ImageWriteError, atomic_write
from rtref.io.srgb import srgb_decode, srgb_encode

__all__ = [
    "ImageReadError",
    "ImageWriteError",
    "WRITE_SUFFIXES",
    "read_image",
    "srgb_decode",
    "srgb_encode",
    "to_srgb8",
    "write_exr",
    "write_image",
    "write_png",
]

_EXR_MAGIC = b"\x76\x2f\x31\x01"
# The header attribute of a variance EXR that gives its estimate's degrees of freedom
# (rtref render --variance; rtref compare reads it).
VARIANCE_DOF = "rtrefVarianceDof"
_JPEG_QUALITY = 95


class ImageReadError(OSError):
    """An image file could not be read; the message names the file and the reason.

    Parameters
    ----------
    path : str or os.PathLike
        The file that was to be read.
    reason : str
        What went wrong, phrased for the user.
    """

    def __init__(self, path: str | os.PathLike[str], reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"cannot read image '{self.path}': {reason}")


def to_srgb8(image: npt.ArrayLike, exposure: float = 0.0) -> np.ndarray:
    """Tone-map a linear image for display: ``round(255 * srgb_encode(2**exposure * L))``.

    Parameters
    ----------
    image : array_like
        Linear RGB, shape ``(H, W, 3)``; ``(H, W)`` and ``(H, W, 1)`` are grey.
    exposure : float
        Exposure in stops: the image is multiplied by ``2 ** exposure`` first.

    Returns
    -------
    numpy.ndarray
        ``uint8`` array of shape ``(H, W, 3)``. NaN maps to 0, values above 1 (after
        exposure) clamp to 255.
    """
    rgb = _as_rgb(image)
    encoded = srgb_encode(rgb.astype(np.float64) * 2.0 ** float(exposure))
    return np.floor(encoded * 255.0 + 0.5).astype(np.uint8)


# ---- Reading ----


def read_image(path: str | os.PathLike[str]) -> np.ndarray:
    """Read an image file as linear RGB.

    EXR (detected by its magic number) is read with OpenEXR: channels ``R``, ``G``,
    ``B`` of the first part, or a single ``Y`` channel as grey; other channels (alpha,
    layers) are ignored. Every other format is decoded by Pillow and converted from sRGB
    to linear with :func:`srgb_decode`: grey and palette images become RGB, alpha is
    dropped, 16-bit PNGs keep all 16 bits, float images (Pillow mode ``F``, e.g. PFM) are
    taken as linear already. Animated files give their first frame.

    Parameters
    ----------
    path : str or os.PathLike
        The image file.

    Returns
    -------
    numpy.ndarray
        ``float32`` array of shape ``(H, W, 3)``, linear RGB, row 0 = top of the image.

    Raises
    ------
    ImageReadError
        If the file is missing or unreadable, is not an image, or has no usable channels;
        the message names the file and says why.
    """
    path = Path(path)
    try:
        with open(path, "rb") as file:
            magic = file.read(4)
    except OSError as error:
        raise ImageReadError(path, (error.strerror or str(error)).lower()) from error
    if magic == _EXR_MAGIC:
        return _read_exr(path)
    if path.suffix.lower() == ".exr":
        raise ImageReadError(path, "not an OpenEXR file (wrong magic number)")
    return _read_pillow(path)


def exr_attribute(path: str | os.PathLike[str], name: str) -> float | None:
    """A float attribute of an EXR file's header, None where the file has none (or is
    not an EXR); :func:`write_exr` writes them."""
    try:
        with open(path, "rb") as file:
            if file.read(4) != _EXR_MAGIC:
                return None
        with OpenEXR.File(str(path), header_only=True) as exr:
            value = exr.header().get(name)
    except (OSError, RuntimeError, ValueError, TypeError):
        return None
    return float(value) if isinstance(value, (int, float)) else None


def _read_exr(path: Path) -> np.ndarray:
    """Linear RGB from the first part of an EXR file."""
    try:
        # separate_channels=True: by default OpenEXR 3.x merges R, G, B (and A) into a
        # single (H, W, 3 or 4) channel called "RGB"/"RGBA"; named channels are clearer.
        with OpenEXR.File(str(path), separate_channels=True) as exr:
            channels = exr.channels()
            planes = {name: channel.pixels for name, channel in channels.items()}
            sampling = {
                name: (channel.xSampling, channel.ySampling) for name, channel in channels.items()
            }
    except (RuntimeError, ValueError, TypeError, OSError) as error:
        raise ImageReadError(path, f"OpenEXR could not read it ({error})") from error

    if {"R", "G", "B"} <= planes.keys():
        names = ["R", "G", "B"]
    elif "Y" in planes:
        names = ["Y"] * 3
    else:
        found = ", ".join(sorted(planes)) or "none"
        raise ImageReadError(path, f"no R, G, B or Y channels (found: {found})")
    for name in set(names):
        if sampling[name] != (1, 1) or planes[name] is None or planes[name].ndim != 2:
            raise ImageReadError(path, f"channel {name} is subsampled or not a flat image")
    return np.stack([planes[name].astype(np.float32) for name in names], axis=-1)


# Pillow decodes 16-bit colour PNGs to 8 bits (it has no 16-bit RGB mode). The decoder
# that does the PNG unfiltering is told only the raw mode, so decoding once with the
# big-endian raw mode (high bytes) and once with the little-endian one (which, on
# big-endian data, picks the low bytes) recovers all 16 bits; both raw modes have the
# full pixel size, so unfiltering is unchanged. Grey+alpha is read as 8-bit RGBA bytes.
_PNG16_RAWMODES = {
    "RGB;16B": ("RGB;16B", "RGB;16L"),
    "RGBA;16B": ("RGBA;16B", "RGBA;16L"),
}


def _decode_with_rawmode(path: Path, rawmode: str) -> np.ndarray:
    """Decode a single-tile image with a replaced raw mode (see ``_PNG16_RAWMODES``)."""
    with Image.open(path) as im:
        im.tile = [tile._replace(args=rawmode) for tile in im.tile]
        im.load()
        return np.asarray(im)


def _png16_grey_or_rgb(path: Path, im: Image.Image) -> np.ndarray | None:
    """All 16 bits of a 16-bit colour or grey+alpha PNG, as ``float64`` in [0, 1].

    Returns ``None`` for any other image, or if Pillow's internals are not as expected
    (then the caller falls back to Pillow's 8-bit decode).
    """
    if im.format != "PNG" or len(im.tile) != 1 or not hasattr(im.tile[0], "_replace"):
        return None
    rawmode = im.tile[0].args
    try:
        if rawmode in _PNG16_RAWMODES:
            high, low = (_decode_with_rawmode(path, r) for r in _PNG16_RAWMODES[rawmode])
            words = high[..., :3].astype(np.uint16) * 256 + low[..., :3]
        elif rawmode == "LA;16B":
            # Each 4-byte pixel L_hi L_lo A_hi A_lo lands in R, G, B, A of an RGBA image.
            raw = _decode_with_rawmode(path, "RGBA").astype(np.uint16)
            words = raw[..., 0] * 256 + raw[..., 1]
        else:
            return None
    except Exception:  # Pillow internals changed: accept 8-bit precision instead.
        return None
    return words.astype(np.float64) / 65535.0


def _read_pillow(path: Path) -> np.ndarray:
    """Linear RGB from any format Pillow decodes."""
    try:
        with Image.open(path) as im:
            encoded = _png16_grey_or_rgb(path, im)
            if encoded is None:
                encoded, is_linear = _pillow_to_float(im)
            else:
                is_linear = False
    except UnidentifiedImageError as error:
        raise ImageReadError(path, "not an image format Pillow recognises") from error
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as error:
        raise ImageReadError(path, f"Pillow could not decode it ({error})") from error

    linear = encoded.astype(np.float32) if is_linear else srgb_decode(encoded)
    if linear.ndim == 2:
        linear = np.repeat(linear[..., None], 3, axis=-1)
    return np.ascontiguousarray(linear, dtype=np.float32)


def _pillow_to_float(im: Image.Image) -> tuple[np.ndarray, bool]:
    """Pixel values of a Pillow image in [0, 1] (grey ``(H, W)`` or ``(H, W, 3)``).

    Returns the array and whether it is linear already (float images) rather than
    sRGB-encoded.
    """
    mode = im.mode
    if mode == "F":
        return np.asarray(im, dtype=np.float64), True
    if mode == "I" or mode.startswith("I;16"):
        # 16-bit grey PNG (mode "I;16", or "I" in older Pillow versions).
        return np.asarray(im, dtype=np.float64) / 65535.0, False
    if mode in ("1", "L", "LA", "La"):
        return np.asarray(im.convert("L"), dtype=np.float64) / 255.0, False
    # RGB, RGBA, palette, CMYK, YCbCr, ...: Pillow converts to 8-bit RGB, dropping alpha.
    return np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0, False


# ---- Writing ----


def _as_rgb(image: npt.ArrayLike) -> np.ndarray:
    """An image as a C-contiguous ``float32`` array of shape ``(H, W, 3)``.

    Grey images, ``(H, W)`` or ``(H, W, 1)``, are repeated into three channels.
    """
    try:
        array = np.asarray(image, dtype=np.float32)
    except (TypeError, ValueError) as error:
        raise ValueError(f"an image must be a numeric array ({error})") from error
    if array.ndim == 2:
        array = array[..., None]
    if array.ndim != 3 or array.shape[2] not in (1, 3) or 0 in array.shape[:2]:
        raise ValueError(
            f"an image must have shape (H, W, 3), (H, W, 1) or (H, W); got {array.shape}"
        )
    if array.shape[2] == 1:
        array = np.repeat(array, 3, axis=2)
    return np.ascontiguousarray(array)


def write_exr(path: str | os.PathLike[str], image: npt.ArrayLike,
              attributes: dict[str, float] | None = None) -> None:
    """Write linear float32 RGB to an OpenEXR file, atomically.

    The file has exactly the channels ``R``, ``G``, ``B`` (32-bit float, lossless ZIP
    compression, scanline storage); values, NaN and Inf included, are stored as they are.

    Parameters
    ----------
    path : str or os.PathLike
        The output file; its folder must exist.
    image : array_like
        Shape ``(H, W, 3)``; ``(H, W)`` and ``(H, W, 1)`` are grey, written to all three
        channels. Dr.Jit tensors are accepted.
    attributes : dict of str to float, optional
        Extra header attributes (:data:`VARIANCE_DOF`), read back by
        :func:`exr_attribute`.

    Raises
    ------
    ImageWriteError
        If the file cannot be written (missing folder, permissions, OpenEXR failure).
    ValueError
        If ``image`` has the wrong shape or is not numeric.
    """
    rgb = _as_rgb(image)
    # Each plane must be contiguous: OpenEXR 3.x silently ignores numpy strides.
    channels = {name: np.ascontiguousarray(rgb[..., i]) for i, name in enumerate("RGB")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              **{k: float(v) for k, v in (attributes or {}).items()}}

    def write(temp: Path) -> None:
        try:
            with OpenEXR.File(header, channels) as exr:
                exr.write(str(temp))  # OpenEXR takes str paths only, not PathLike
        except RuntimeError as error:
            raise ImageWriteError(path, f"OpenEXR failed ({error})") from error

    atomic_write(path, write)


def _write_8bit(
    path: str | os.PathLike[str], image: npt.ArrayLike, exposure: float, fmt: str
) -> None:
    """Write an 8-bit sRGB file in Pillow format ``fmt`` (``"PNG"`` or ``"JPEG"``)."""
    pixels = Image.fromarray(to_srgb8(image, exposure))
    options = {"quality": _JPEG_QUALITY} if fmt == "JPEG" else {}

    def write(temp: Path) -> None:
        try:
            pixels.save(temp, format=fmt, **options)
        except (OSError, ValueError) as error:
            raise ImageWriteError(path, f"Pillow failed ({error})") from error

    atomic_write(path, write)


def write_png(path: str | os.PathLike[str], image: npt.ArrayLike, exposure: float = 0.0) -> None:
    """Write an 8-bit sRGB PNG, atomically: ``round(255 * srgb_encode(2**exposure * L))``.

    Parameters
    ----------
    path : str or os.PathLike
        The output file; its folder must exist.
    image : array_like
        Linear RGB, shape ``(H, W, 3)``; ``(H, W)`` and ``(H, W, 1)`` are grey.
    exposure : float
        Exposure in stops (the image is multiplied by ``2 ** exposure``). Values are
        clamped to [0, 1] after exposure; NaN becomes 0 (black).

    Raises
    ------
    ImageWriteError
        If the file cannot be written.
    ValueError
        If ``image`` has the wrong shape or is not numeric.
    """
    _write_8bit(path, image, exposure, "PNG")


_WRITERS: dict[str, Callable[[str | os.PathLike[str], npt.ArrayLike, float], None]] = {
    ".exr": lambda path, image, exposure: write_exr(path, image),
    ".png": write_png,
    ".jpg": lambda path, image, exposure: _write_8bit(path, image, exposure, "JPEG"),
    ".jpeg": lambda path, image, exposure: _write_8bit(path, image, exposure, "JPEG"),
}

#: File suffixes :func:`write_image` accepts (lower case; matching ignores case).
WRITE_SUFFIXES: tuple[str, ...] = tuple(_WRITERS)


def write_image(path: str | os.PathLike[str], image: npt.ArrayLike, exposure: float = 0.0) -> None:
    """Write an image atomically, in the format its suffix names.

    ``.exr``: linear float32 RGB, as :func:`write_exr` (``exposure`` does not apply: an
    EXR holds the radiance itself). ``.png``: 8-bit sRGB after exposure and clamping, as
    :func:`write_png`. ``.jpg``/``.jpeg``: the same as PNG, JPEG quality 95.

    Parameters
    ----------
    path : str or os.PathLike
        The output file; its folder must exist. The suffix is matched ignoring case.
    image : array_like
        Linear RGB, shape ``(H, W, 3)``; ``(H, W)`` and ``(H, W, 1)`` are grey. Dr.Jit
        tensors are accepted.
    exposure : float
        Exposure in stops for the 8-bit formats.

    Raises
    ------
    ImageWriteError
        If the suffix is not one of :data:`WRITE_SUFFIXES` or the file cannot be written.
    ValueError
        If ``image`` has the wrong shape or is not numeric.
    """
    suffix = Path(path).suffix.lower()
    writer = _WRITERS.get(suffix)
    if writer is None:
        accepted = ", ".join(WRITE_SUFFIXES)
        found = f"'{suffix}'" if suffix else "no suffix"
        raise ImageWriteError(path, f"unknown image format ({found}); use one of {accepted}")
    writer(path, image, exposure)
