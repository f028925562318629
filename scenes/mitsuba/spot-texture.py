"""Writes spot-texture.png beside this script: a 6 x 4 sRGB image for a spot light's
projected ``texture``, asymmetric along both axes so that a flip or a swap of u and v
moves colour: red rises from the left column to the right, green from the bottom row to
the top, blue alternates in a checker. No texel is black, so the whole beam is lit.

Run: PYTHONPATH=src python scenes/mitsuba/spot-texture.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

W, H = 6, 4


def texels() -> np.ndarray:
    """The 8-bit RGB texels, row 0 the image's top."""
    col, row = np.meshgrid(np.arange(W), np.arange(H))
    img = np.empty((H, W, 3), np.uint8)
    img[..., 0] = 40 + (215 * col) // (W - 1)
    img[..., 1] = 255 - (200 * row) // (H - 1)
    img[..., 2] = np.where((col + row) % 2 == 0, 60, 220)
    return img


if __name__ == "__main__":
    Image.fromarray(texels(), "RGB").save(Path(__file__).with_suffix(".png"))
