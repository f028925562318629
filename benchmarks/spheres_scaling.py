"""Cost per sample against the number of primitives: rtref and Mitsuba 3, same run.

Usage::

    .venv/bin/python benchmarks/spheres_scaling.py [--counts 1 16 64 256 1024]
        [--width 128] [--height 96] [--spp 16] [--max-depth 4] [--repeats 3]

The scene: ``N`` small matte spheres on a square grid on a matte floor, a point light
and a dim environment, rendered by rtref's ``path`` and by Mitsuba's ``path`` on the scene
converted by ``rtref.to_mitsuba`` (both on Dr.Jit's LLVM backend, in this process). Per
renderer and ``N``: the median over ``--repeats`` renders (after a warm-up that compiles)
of the wall time per camera sample [ns]. rtref's is ``film.timing.wall / samples``;
Mitsuba's is ``mi.render`` to ``dr.sync_thread()``.

Goals: rtref's cost at N = 1024 at most 2x its cost at N = 16, and at most 1.5x
Mitsuba's at N = 1024. Run it with ``PYTHONPATH`` at another checkout's ``src`` to print
that checkout's figures (before and after a change).
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

GOAL_GROWTH = 2.0  # rtref ns/sample at N = 1024 over N = 16
GOAL_RATIO = 1.5  # rtref over Mitsuba at N = 1024


def scene_xml(n: int) -> str:
    """``n`` spheres of radius 0.12 on a grid in front of the camera, on the floor."""
    side = math.ceil(math.sqrt(n))
    spacing = 4.0 / side
    spheres = []
    for k in range(n):
        i, j = divmod(k, side)
        x = 3.0 + (i + 0.5) * spacing
        y = -2.0 + (j + 0.5) * spacing
        r = min(0.12, 0.4 * spacing)
        c = ((k * 37) % 10 / 10 * 0.6 + 0.2, (k * 53) % 10 / 10 * 0.6 + 0.2, 0.5)
        spheres.append(f'<sphere radius="{r:.4f}"><surface><color r="{c[0]:.2f}" '
                       f'g="{c[1]:.2f}" b="{c[2]:.2f}"/></surface>'
                       f'<position x="{x:.4f}" y="{y:.4f}" z="{r - 1:.4f}"/></sphere>')
    return f"""<?xml version="1.0"?>
<scene>
  <camera fov="50"><position x="0" y="0" z="1.2"/><rotate x="0" y="0.07" z="0"/></camera>
  <background><color r="0.05" g="0.06" b="0.08"/></background>
  <light int="20"><color r="1" g="0.95" b="0.9"/><position x="3" y="2" z="4"/></light>
  {chr(10).join(spheres)}
  <plane><surface><color r="0.7" g="0.7" b="0.65"/></surface>
    <position x="0" y="0" z="-1"/></plane>
</scene>
"""


def bench(n: int, args, folder: Path) -> tuple[float, float]:
    import mitsuba as mi
    from _timing import mitsuba_time_per_sample, time_per_sample

    import rtref

    path = folder / f"spheres-{n}.xml"
    path.write_text(scene_xml(n))
    scene = rtref.load(path)
    opts = dict(integrator="path", aa="stochastic", spp=args.spp, max_depth=args.max_depth)
    rt = time_per_sample(scene, args.width, args.height, args.repeats, **opts)
    ms = mi.load_dict(rtref.to_mitsuba(scene, width=args.width, height=args.height, **opts))
    mt = mitsuba_time_per_sample(ms, args.spp, args.repeats)
    return rt * 1e9, mt * 1e9


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--counts", type=int, nargs="+", default=[1, 16, 64, 256, 1024])
    p.add_argument("--width", type=int, default=128)
    p.add_argument("--height", type=int, default=96)
    p.add_argument("--spp", type=int, default=16)
    p.add_argument("--max-depth", type=int, default=4)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)

    import rtref  # noqa: F401, I001 - before drjit and mitsuba: selects a working libLLVM

    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    print(f"rtref from {Path(rtref.__file__).parent}; Mitsuba {mi.__version__}; "
          f"{args.width}x{args.height}, {args.spp} spp, max depth {args.max_depth}")
    rows = {}
    with tempfile.TemporaryDirectory(prefix="rtref-spheres-") as tmp:
        for n in args.counts:
            rows[n] = bench(n, args, Path(tmp))
            rt, mt = rows[n]
            print(f"N = {n:5d}: rtref {rt:8.0f} ns/sample, Mitsuba {mt:7.0f} ns/sample, "
                  f"ratio {rt / mt:5.2f}", flush=True)
    if 16 in rows and 1024 in rows:
        growth = rows[1024][0] / rows[16][0]
        ratio = rows[1024][0] / rows[1024][1]
        print(f"rtref growth N=16 -> 1024: {growth:.2f}x (goal <= {GOAL_GROWTH:g}): "
              f"{'MET' if growth <= GOAL_GROWTH else 'NOT MET'}")
        print(f"rtref / Mitsuba at N=1024: {ratio:.2f} (goal <= {GOAL_RATIO:g}): "
              f"{'MET' if ratio <= GOAL_RATIO else 'NOT MET'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
