"""What textures and bump maps cost: a textured, bump-mapped sphere against a plain one.

Usage::

    .venv/bin/python benchmarks/texture_cost.py [--width 512] [--height 384] [--repeats 7]

Both scenes are scenes/9-bumpmap.xml's sphere and light; the "textured" one adds the
chequerboard texture of scenes/8-texture.xml to the bump map, the "colour" one a
coloured chequerboard (three different channels) instead. Whitted at ``aa=none``.

Two figures per scene: the median wall time per camera ray of a ``--width`` x
``--height`` render after a warm-up render, and the cost per sample, the slope of the
wall time against the sample count over renders of 1, 4 and 16 times that size
(``_timing.marginal_costs``); the fixed cost of a render (tracing the kernel, 0.5-1 ms)
is the line's intercept. Goal: a textured, bump-mapped sphere costs at most
1.5 times a plain one per sample, i.e. the ratio of the slopes.
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import _timing
import numpy as np

import rtref  # before drjit: picks a working libLLVM

ROOT = Path(__file__).resolve().parent.parent


def coloured(image_map):
    """The chequerboard with its light checks orange and its dark ones blue."""
    m = copy.deepcopy(image_map)
    light = m.pixels.mean(axis=2, keepdims=True) > 0.2
    m.pixels = np.where(light, [0.9, 0.5, 0.1], [0.05, 0.1, 0.4]).astype(np.float32)
    return m


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=512)
    ap.add_argument("--height", type=int, default=384)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    bumpy = rtref.load(ROOT / "scenes" / "9-bumpmap.xml")
    checker = rtref.load(ROOT / "scenes" / "8-texture.xml").objects[0].surface.texture
    textured = copy.deepcopy(bumpy)
    textured.objects[0].surface.texture = checker
    plain = copy.deepcopy(bumpy)
    plain.objects[0].surface.bumpmap = None
    colour = copy.deepcopy(textured)
    colour.objects[0].surface.texture = coloured(checker)
    w, h = args.width, args.height
    sizes = [(w, h), (2 * w, 2 * h), (4 * w, 4 * h)]
    print(f"sphere, whitted aa=none; wall per sample at {w}x{h}; cost per sample and "
          f"fixed cost of a render from {w}x{h} to {4 * w}x{4 * h}:")
    scenes = {"plain": plain, "textured + bump-mapped": textured,
              "colour texture + bump": colour}
    rows = _timing.marginal_costs(scenes, sizes, args.repeats)
    for name, scene in scenes.items():
        wall = _timing.time_per_sample(scene, w, h, args.repeats)
        print(f"  {name:24s} {wall * 1e9:6.1f} ns wall, {rows[name][0] * 1e9:6.2f} ns per "
              f"sample, {rows[name][1] * 1e3:5.2f} ms fixed")
    base = rows["plain"][0]
    for name in ("textured + bump-mapped", "colour texture + bump"):
        print(f"  ratio per sample, {name:24s} {rows[name][0] / base:5.2f}  (goal <= 1.5)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
