"""What textures and bump maps cost: a textured, bump-mapped sphere against a plain one.

Usage::

    .venv/bin/python benchmarks/texture_cost.py [--width 512] [--height 384] [--repeats 7]

Both scenes are scenes/9-bumpmap.xml's sphere and light; the "textured" one adds the
chequerboard texture of scenes/8-texture.xml to the bump map. Whitted at ``aa=none``,
median wall time per camera ray after a warm-up render. Goal (issue 4): ratio <= 1.5.
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import _timing

import rtref  # before drjit: picks a working libLLVM

ROOT = Path(__file__).resolve().parent.parent


def time_per_sample(scene, args) -> float:
    return _timing.time_per_sample(scene, args.width, args.height, args.repeats)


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
    t_tex, t_plain = time_per_sample(textured, args), time_per_sample(plain, args)
    print(f"sphere at {args.width}x{args.height}, whitted aa=none:")
    print(f"  textured + bump-mapped {t_tex * 1e9:8.1f} ns per sample")
    print(f"  plain                  {t_plain * 1e9:8.1f} ns per sample")
    print(f"  ratio                  {t_tex / t_plain:8.2f}  (goal <= 1.5)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
