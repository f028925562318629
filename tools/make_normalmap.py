"""Write scenes/mitsuba/normalmap-waves.png: the tangent-space normals (``rgb = (n + 1) / 2``,
8 bits, read with ``raw`` true) of the height field ``h = 0.06 (sin 2 pi x + cos 2 pi y)``
over one period in x and y on 32 x 16 texels, tilted up to about 47 degrees, so blue
stays above 1/2 (Mitsuba's normalmap; rtref.materials.bump.normal_map_normal).

Run from the repository root: ``python tools/make_normalmap.py``."""

from pathlib import Path

import numpy as np
from PIL import Image

W, H, A = 32, 16, 0.06


def main() -> None:
    x = (np.arange(W) + 0.5) / W
    y = (np.arange(H) + 0.5) / H
    X, Y = np.meshgrid(x, y)
    # the slopes of h, doubled (steeper bumps than the height alone would give)
    dh_dx = A * 2 * np.pi * np.cos(2 * np.pi * X) * 2
    dh_dy = -A * 2 * np.pi * np.sin(2 * np.pi * Y) * 2
    n = np.dstack([-dh_dx, -dh_dy, np.ones_like(X)])
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    rgb = np.round((n + 1) / 2 * 255).astype(np.uint8)
    out = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba" / "normalmap-waves.png"
    Image.fromarray(rgb, "RGB").save(out)
    print(out, "blue min", rgb[..., 2].min(), "tilt max",
          np.degrees(np.arccos(n[..., 2].min())))


if __name__ == "__main__":
    main()
