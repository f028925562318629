"""What CSG costs: a sample of a CSG scene against the same primitives without CSG.

Usage::

    .venv/bin/python benchmarks/csg_cost.py [--scene scenes/7-csg-difference.xml]
        [--width 256] [--height 192] [--spp 16] [--repeats 7]

The "plain" scene is the CSG scene with every CSG tree replaced by its leaves, placed
where the tree puts them, with the surfaces they show: the same primitives, shadows and
lobes, only without the set operation. Both are rendered with Whitted at ``aa=none``
(one ray per pixel, deterministic) ``--spp`` times; the figure is the median wall time
per camera ray after a warm-up render, and the ratio CSG / plain. Also printed: each CSG
tree's depth, leaves and interval storage per lane (two floats and two face ids per
leaf, see rtref.geometry.csg). Goal: the difference scene's ratio <= 1.5.
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import _timing

import rtref  # before drjit: picks a working libLLVM

ROOT = Path(__file__).resolve().parent.parent


def without_csg(scene):
    """The scene with each CSG tree replaced by its placed leaves."""
    from rtref.scene.description import Transform
    from rtref.scene.flatten import flatten

    flat = flatten(scene)
    free, trees = flat.free, flat.trees
    plain = copy.copy(scene)
    objects = []
    for p in free + [leaf for t in trees for leaf in t.leaves]:
        obj = copy.copy(p.obj)
        obj.surface = p.surface
        # Recover fractions of a turn from the composed rotation: R = Rz Ry Rx.
        import numpy as np

        R = p.rotation
        ry = np.arcsin(-np.clip(R[2, 0], -1, 1))
        rx = np.arctan2(R[2, 1], R[2, 2])
        rz = np.arctan2(R[1, 0], R[0, 0])
        obj.transform = Transform(position=tuple(map(float, p.position)),
                                  rotate=tuple(float(a / (2 * np.pi)) for a in (rx, ry, rz)))
        objects.append(obj)
    plain.objects = objects
    return plain


def time_per_sample(scene, args) -> float:
    return _timing.time_per_sample(scene, args.width, args.height, args.repeats)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", type=Path, default=ROOT / "scenes" / "7-csg-difference.xml")
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=192)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    scene = rtref.load(args.scene)
    from rtref.device.scene import build

    dev = build(scene, 4, 4)
    for k, solid in enumerate(dev.geometry.solids):
        print(f"CSG tree {k}: depth {solid.depth}, {len(solid.leaves)} leaves, interval "
              f"storage per lane {solid.storage_floats} floats + {solid.storage_floats} "
              f"face ids ({solid.storage_floats * 8} bytes)")
    csg = time_per_sample(scene, args)
    plain = time_per_sample(without_csg(scene), args)
    print(f"{args.scene.name} at {args.width}x{args.height}, whitted aa=none:")
    print(f"  CSG    {csg * 1e9:8.1f} ns per sample")
    print(f"  plain  {plain * 1e9:8.1f} ns per sample (same primitives, no CSG)")
    print(f"  ratio  {csg / plain:8.2f}  (goal <= 1.5)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
