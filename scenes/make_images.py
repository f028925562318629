"""Write the generated texture images the scenes use, deterministically.

    python scenes/make_images.py          # writes scenes/textures/*.png

* ``textures/checker.png``: 512 x 512 pixels, 8 x 8 checks of 64 pixels (crisp under
  bilinear magnification), 8-bit sRGB RGB,
  alternating light and dark grey; the bottom-left check is light. Each check is a
  whole number of texels, so with bilinear filtering a check's interior is exact and
  only a one-texel band at its edges blends.
* ``textures/bumps.png``: 128 x 128 pixels, 16-bit grey, a random smooth height field
  (white noise from a fixed seed, low-pass filtered in the Fourier domain, so it is
  periodic: repeated tiles join without a seam). Stored sRGB-encoded, so that the grey
  value the renderer decodes (scene format: PNG is sRGB) is the field itself, spanning
  [0, 1].

Only numpy and Pillow; the same bytes on every run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent
OUT = HERE / "textures"

SEED = 20020601  # fixed: the images are part of the scenes
CHECKER_SIZE, CHECKS = 512, 8
CHECKER_LIGHT, CHECKER_DARK = 230, 40  # sRGB-encoded 8-bit values
BUMPS_SIZE = 128
BUMPS_FEATURE = 4.0  # pixels: the Gaussian low-pass's standard deviation in space


def srgb_encode(x: np.ndarray) -> np.ndarray:
    """Linear [0, 1] to sRGB-encoded [0, 1] (IEC 61966-2-1), as rtref decodes it."""
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.04045 / 12.92, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def checker() -> np.ndarray:
    """(H, W, 3) uint8; row 0 is the top, so the bottom-left check is row H-1, col 0."""
    check = CHECKER_SIZE // CHECKS
    i, j = np.mgrid[0:CHECKER_SIZE, 0:CHECKER_SIZE]
    rows_from_bottom = (CHECKER_SIZE - 1 - i) // check
    light = (rows_from_bottom + j // check) % 2 == 0
    v = np.where(light, CHECKER_LIGHT, CHECKER_DARK).astype(np.uint8)
    return np.repeat(v[..., None], 3, axis=2)


def bumps() -> np.ndarray:
    """(H, W) uint16: a periodic Gaussian random field, linear values in [0, 1]."""
    rng = np.random.default_rng(SEED)
    noise = rng.standard_normal((BUMPS_SIZE, BUMPS_SIZE))
    f = np.fft.fftfreq(BUMPS_SIZE)  # cycles per pixel
    f2 = f[:, None] ** 2 + f[None, :] ** 2
    # A Gaussian blur of std sigma has the transfer function exp(-2 pi^2 sigma^2 f^2).
    field = np.fft.ifft2(np.fft.fft2(noise) * np.exp(-2 * np.pi**2 * BUMPS_FEATURE**2 * f2))
    g = field.real
    g = (g - g.min()) / (g.max() - g.min())
    return np.round(srgb_encode(g) * 65535.0).astype(np.uint16)


def main() -> None:
    OUT.mkdir(exist_ok=True)
    Image.fromarray(checker()).save(OUT / "checker.png", optimize=True)
    # A uint16 array is Pillow mode "I;16", written as a 16-bit grey PNG.
    Image.fromarray(bumps()).save(OUT / "bumps.png", optimize=True)
    for name in ("checker.png", "bumps.png"):
        print(f"wrote {OUT / name} ({(OUT / name).stat().st_size} bytes)")


if __name__ == "__main__":
    main()
