"""Writes envmap-sky.exr beside this script: a 64 x 32 latitude-longitude sky for
Mitsuba's ``envmap`` (row 0 the zenith, +y up in the map's frame): a blue gradient above
the horizon, a dim brown ground below, and a small sun about 35 degrees above the
horizon, some 10^3 times brighter than the sky, so that importance sampling matters.

Run: PYTHONPATH=src python scenes/mitsuba/envmap-sky.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rtref  # noqa: F401  (chooses the Dr.Jit backend before io imports it)
from rtref.io.images import write_exr

W, H = 64, 32


def sky() -> np.ndarray:
    # Texel (i, j): phi = 2 pi (i + 1/2) / W, theta = pi j / (H - 1), Mitsuba's
    # texel-centred phi and row-aligned theta.
    phi = 2 * np.pi * (np.arange(W) + 0.5) / W
    theta = np.pi * np.arange(H) / (H - 1)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    up = np.cos(th)  # local +y
    img = np.empty((H, W, 3), np.float64)
    above = up > 0
    t = np.clip(up, 0, 1)[..., None]
    img[:] = np.where(above[..., None], (1 - t) * np.array([0.9, 0.95, 1.0])
                      + t * np.array([0.25, 0.45, 0.95]), np.array([0.12, 0.09, 0.06]))
    # The sun: 2 x 2 texels around phi ~ 0.3 turn, theta ~ 55 degrees.
    sun = (np.abs(ph - 2 * np.pi * 0.3) < 2 * np.pi / W) & (np.abs(th - np.radians(55)) < 0.11)
    img[sun] = (900.0, 800.0, 600.0)
    return img.astype(np.float32)


if __name__ == "__main__":
    write_exr(Path(__file__).with_suffix(".exr"), sky())
