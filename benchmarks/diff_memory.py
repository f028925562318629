"""Time and peak memory of one reverse-mode pass of the path tracer against one primal
render, on the Cornell box (the goal: reverse <= 4x the primal's peak memory,
independent of max_depth).

Peak memory is Dr.Jit's own allocation watermark for the backend in use
(``dr.detail.malloc_watermark``: every array and kernel buffer, not the Python process),
cleared before each measurement. Each measurement renders once first so that kernel
compilation is not in the time.

    .venv/bin/python benchmarks/diff_memory.py [--width 256 --height 192 --spp 16]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import rtref  # first: picks a working libLLVM
from rtref.core.backend import dr

SCENE = Path(__file__).parent.parent / "scenes" / "cornell-diffuse.xml"
KEYS = ("left.surface.color", "right.surface.color", "lamp.surface.emission")


def backend():
    return dr.backend_v(dr.auto.ad.Float)


def measure(scene, reverse: bool, **kw) -> tuple[float, int]:
    params = rtref.traverse(scene)
    for k in KEYS:
        if reverse:
            dr.enable_grad(params[k])
        else:
            dr.disable_grad(params[k])

    def once():
        img = rtref.render(scene, **kw)
        if reverse:
            dr.backward(dr.mean(dr.ravel(img)))
            dr.eval([dr.grad(params[k]) for k in KEYS])
        else:
            dr.eval(img)
        dr.sync_thread()

    once()  # compile
    dr.sync_thread()
    dr.detail.malloc_clear_statistics()
    t0 = time.perf_counter()
    once()
    seconds = time.perf_counter() - t0
    return seconds, dr.detail.malloc_watermark(backend())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=192)
    ap.add_argument("--spp", type=int, default=16)
    args = ap.parse_args()
    scene = rtref.load(SCENE)
    print(f"Cornell box ({SCENE.name}) {args.width}x{args.height}, {args.spp} spp, "
          f"integrator path, gradients of {len(KEYS)} parameters")
    print(f"{'max_depth':>9} {'primal s':>9} {'reverse s':>10} {'time x':>7} "
          f"{'primal MiB':>11} {'reverse MiB':>12} {'memory x':>9}")
    for depth in (4, 8, 16, 64):
        kw = dict(integrator="path", width=args.width, height=args.height, spp=args.spp,
                  max_depth=depth, seed=0)
        tp, mp = measure(scene, False, **kw)
        tr, mr = measure(scene, True, **kw)
        print(f"{depth:9d} {tp:9.3f} {tr:10.3f} {tr / tp:7.2f} {mp / 2**20:11.1f} "
              f"{mr / 2**20:12.1f} {mr / mp:9.2f}")


if __name__ == "__main__":
    main()
