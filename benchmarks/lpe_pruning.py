"""What "only what is called for" saves: kernel compilation and render time of each
scene as rtref compiles it (lobes the scene lacks are not traced, rtref.device.effects; with an
expression also what the expression excludes, rtref.lpe.filter) against the same scene
compiled with every lobe enabled (diffuse, Phong, Schlick, mirror, dielectric), and the
speed of ``--paths LDE`` against the full path tracer at the same spp.

Usage::

    .venv/bin/python benchmarks/lpe_pruning.py [--width 128] [--height 96] [--spp 64]
        [--repeats 5] [--disk-cache]

Each configuration runs in a fresh Dr.Jit kernel cache (unless ``--disk-cache``): the
first render's kernel compilation time is the compile column; the render column is the
median wall time of ``--repeats`` further renders (kernels compiled, execution only).
Images of the pruned and unpruned LPE renders are checked to be identical.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from dataclasses import replace
from pathlib import Path

import rtref  # before drjit: picks a working libLLVM

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import with_fresh_kernel_cache  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCENES = [("cornell-diffuse.xml", "path"), ("11-cornell-area.xml", "path"),
          ("glass-under-area-light.xml", "path"), ("2-mirror.xml", "whitted"),
          ("3-highlight.xml", "whitted")]
ALL_LOBES = dict(diffuse=True, phong=True, schlick=True, mirror=True, dielectric=True)


def _render(scene, all_lobes: bool, **opts):
    """(compile s, wall s, image) of one render; ``all_lobes`` compiles every lobe."""
    import numpy as np

    from rtref.device import scene as device
    from rtref.rendering.render import render_result

    build = device.build
    if all_lobes:
        def build_all(*a, **k):
            dev = build(*a, **k)
            dev.effects = replace(dev.effects, **ALL_LOBES)
            return dev
        device.build = build_all
    try:
        r = render_result(scene, **opts)
    finally:
        device.build = build
    t = r.film.timing
    return t.compile, t.wall, np.asarray(r.film.image)


def measure(scene, repeats: int, all_lobes: bool = False, **opts):
    compile_s, _, img = _render(scene, all_lobes, **opts)
    walls = [_render(scene, all_lobes, **opts)[1] for _ in range(repeats)]
    return compile_s, statistics.median(walls), img


def run(args, _cache_dir) -> int:
    import numpy as np

    common = dict(width=args.width, height=args.height, spp=args.spp, seed=1)
    print(f"{args.width}x{args.height}, {args.spp} spp, median of {args.repeats}; "
          "compile = kernel compilation of the first render")
    print()
    print("| scene | integrator | paths | compiled | compile [s] | render [s] | "
          "compile saved | render saved |")
    print("|---|---|---|---|---|---|---|---|")
    for name, integrator in SCENES:
        scene = rtref.load(ROOT / "scenes" / name)
        opts = dict(common, integrator=integrator)
        if integrator == "whitted":
            opts.update(aa="super", spp=16)  # 16 distinct rays per pixel (deterministic)
        c_all, w_all, _ = measure(scene, args.repeats, all_lobes=True, **opts)
        c, w, _ = measure(scene, args.repeats, **opts)
        print(f"| {name} | {integrator} | all | every lobe | {c_all:.2f} | {w_all:.3f} | "
              f"| |")
        print(f"| {name} | {integrator} | all | scene's lobes | {c:.2f} | {w:.3f} | "
              f"{1 - c / c_all:+.0%} | {1 - w / w_all:+.0%} |")
        for expr in ("LDE",):
            c0, w0, img0 = measure(scene, args.repeats, paths=expr, prune=False, **opts)
            c1, w1, img1 = measure(scene, args.repeats, paths=expr, **opts)
            same = "" if np.array_equal(img0, img1) else " IMAGES DIFFER"
            print(f"| {name} | {integrator} | {expr} | lobes, no LPE pruning | {c0:.2f} | "
                  f"{w0:.3f} | | |")
            print(f"| {name} | {integrator} | {expr} | lobes + LPE pruning | {c1:.2f} | "
                  f"{w1:.3f} | {1 - c1 / c0:+.0%} | {1 - w1 / w0:+.0%}{same} |")
    print()
    # ---- LDE against the full path tracer, same spp ----
    for name in ("cornell-diffuse.xml", "11-cornell-area.xml"):
        scene = rtref.load(ROOT / "scenes" / name)
        opts = dict(common, integrator="path")
        _render(scene, False, **opts)  # compile both first
        _render(scene, False, paths="LDE", **opts)
        fulls, ldes = [], []
        for _ in range(args.repeats):  # interleaved: drifts of the machine's load cancel
            fulls.append(_render(scene, False, **opts)[1])
            ldes.append(_render(scene, False, paths="LDE", **opts)[1])
        w_full, w_lde = statistics.median(fulls), statistics.median(ldes)
        print(f"{name}: path {w_full:.3f} s, --paths LDE {w_lde:.3f} s at {args.spp} spp: "
              f"LDE {w_full / w_lde:.2f}x faster")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--disk-cache", action="store_true",
                    help="keep Dr.Jit's on-disk kernel cache (compile times then shrink)")
    args = ap.parse_args(argv)
    return with_fresh_kernel_cache(run, args)


if __name__ == "__main__":
    sys.exit(main())
