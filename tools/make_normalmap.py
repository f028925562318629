"""Write scenes/mitsuba/normalmap-waves.png and normalmap-uvsphere.obj.

The image: the tangent-space normals (``rgb = (n + 1) / 2``,
8 bits, read with ``raw`` true) of the height field ``h = 0.06 (sin 2 pi x + cos 2 pi y)``
over one period in x and y on 32 x 16 texels, tilted up to about 47 degrees, so blue
stays above 1/2 (Mitsuba's normalmap; rtref.materials.bump.normal_map_normal).

The mesh: a unit sphere of 24 x 12 latitude-longitude quads (two triangles each, counter-
clockwise from outside) with vertex normals (the positions) and UVs ``(phi / 2 pi,
1 - theta / pi)``, so that its interpolated normals differ from the faces' by up to 7
degrees: the frame of a smooth mesh's normal map.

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


def uv_sphere(path: Path, nu: int = 24, nv: int = 12) -> None:
    out_v, out_n, out_t = [], [], []
    for j in range(nv + 1):
        th = np.pi * j / nv
        for i in range(nu + 1):
            ph = 2 * np.pi * i / nu
            p = (np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th))
            out_v.append("v {:.7f} {:.7f} {:.7f}".format(*p))
            out_n.append("vn {:.7f} {:.7f} {:.7f}".format(*p))
            out_t.append(f"vt {i / nu:.7f} {1 - j / nv:.7f}")
    faces = []
    for j in range(nv):
        for i in range(nu):
            a, b = j * (nu + 1) + i + 1, j * (nu + 1) + i + 2
            c, d = b + nu + 1, a + nu + 1
            for f in ((a, d, c), (a, c, b)):
                faces.append("f " + " ".join(f"{k}/{k}/{k}" for k in f))
    path.write_text("\n".join(["# written by tools/make_normalmap.py", *out_v, *out_n,
                                 *out_t, *faces]) + "\n")


if __name__ == "__main__":
    main()
    uv_sphere(Path(__file__).resolve().parent.parent / "scenes" / "mitsuba"
              / "normalmap-uvsphere.obj")
