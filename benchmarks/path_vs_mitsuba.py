"""rtref's path tracer against Mitsuba 3's ``path`` integrator, same scene, same run.

Usage::

    .venv/bin/python benchmarks/path_vs_mitsuba.py [--width 256] [--height 192]
        [--spp 64] [--max-depth 8] [--repeats 5] [--disk-cache]

The scene is ``scenes/bench-path.xml``: matte spheres and a glass sphere on a matte
floor, an emitting sphere (area light), a point light and a dim uniform environment,
translated to Mitsuba by ``benchmarks/mitsuba_dict.py`` (exactly: the two renderers
estimate the same image, which ``tests/test_path_mitsuba.py`` checks pixel by pixel).
Both render the same resolution, samples per pixel and ``max_depth`` (the same meaning in
both), with Russian roulette from 5 bounces, a box pixel filter and, for Mitsuba, the
``independent`` sampler.

What is measured, per renderer, in this one process (both on Dr.Jit's LLVM backend):

- **compile**: a warm-up render first. rtref: ``film.timing.compile`` of that render
  (Dr.Jit's code generation + LLVM time from the kernel history). Mitsuba: the warm-up
  render's time minus the median steady time (its kernel-history compile time is shown
  beside it as a cross-check).
- **execute**: the median over ``--repeats`` renders (seeds 1, 2, ...) of the wall time
  from the start of the render to ``dr.sync_thread()``. Scene loading (rtref's device
  build, ``mi.load_dict``) is outside the clock for both. rtref's render includes its
  per-pixel variance; Mitsuba's includes developing its film.
- **samples/s**: camera paths per second, ``W * H * spp / execute``.

By default Dr.Jit's on-disk kernel cache is pointed at a fresh temporary folder (``HOME``
is set before Dr.Jit starts), so that "compile" is real compilation and not a cache load;
``--disk-cache`` keeps the user's ``~/.drjit`` instead.

Goal: rtref path / Mitsuba path samples/s >= 2.5.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "scenes" / "bench-path.xml"
GOAL_RATIO = 2.5


@dataclass
class Row:
    name: str
    compile: float  # seconds
    compile_note: str
    execute: float  # median steady render, seconds
    samples: int  # camera paths per render

    @property
    def samples_per_second(self) -> float:
        return self.samples / self.execute


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--width", type=int, default=256)
    p.add_argument("--height", type=int, default=192)
    p.add_argument("--spp", type=int, default=64, help="samples per pixel, both renderers")
    p.add_argument("--max-depth", type=int, default=8, help="path segments, both renderers")
    p.add_argument("--repeats", type=int, default=5, help="timed renders after warm-up")
    p.add_argument("--disk-cache", action="store_true",
                   help="use the user's ~/.drjit kernel cache (compile = cache load)")
    return p.parse_args(argv)


def bench_rtref(scene, W: int, H: int, spp: int, max_depth: int, repeats: int):
    """rtref path: (row, wall time of the whole first ``render_result`` call, device build
    included, the warm-up image)."""
    import numpy as np

    from rtref.rendering.render import render_result

    def once(seed: int):
        return render_result(scene, integrator="path", aa="stochastic", spp=spp, width=W,
                             height=H, max_depth=max_depth, seed=seed).film

    t0 = time.perf_counter()
    film = once(0)
    first_call = time.perf_counter() - t0
    first = film.timing
    steady = statistics.median(once(1 + i).timing.wall for i in range(repeats))
    note = f"history, {first.kernels} entries (JIT kernels, memcpy, memset)"
    row = Row("rtref path", first.compile, note, steady, first.samples)
    return row, first_call, np.asarray(film.image, dtype=np.float64)


def bench_mitsuba(base: dict, W: int, H: int, spp: int, repeats: int):
    """Mitsuba path: warm-up render, then the median of ``repeats`` (seeds differ; the
    seed is opaque to Dr.Jit in Mitsuba 3.9, so the kernel is reused). Returns the row and
    the warm-up image."""
    import drjit as dr
    import mitsuba as mi
    import numpy as np

    scene = mi.load_dict(base)

    def once(seed: int):
        t0 = time.perf_counter()
        img = mi.render(scene, spp=spp, seed=seed)
        dr.eval(img)
        dr.sync_thread()
        return time.perf_counter() - t0, img

    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history_clear()
    first, img = once(0)
    history = dr.kernel_history()
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    jit_compile = sum(k.get("codegen_time", 0) + k.get("backend_time", 0)
                      for k in history) / 1e3
    hits = sum(1 for k in history if k.get("cache_hit"))
    steady = statistics.median(once(1 + i)[0] for i in range(repeats))
    note = f"history {jit_compile:.3f} s, {len(history)} kernels, {hits} cached"
    row = Row("mitsuba path", max(first - steady, 0.0), note, steady, W * H * spp)
    return row, np.asarray(img, dtype=np.float64)


def print_table(rows: list[Row], W: int, H: int, spp: int, max_depth: int) -> None:
    header = (f"{'renderer':<14} {'compile s':>10} {'execute ms':>11} {'Msamples/s':>11}"
              f"   compile detail")
    print(f"\nscene {SCENE.relative_to(ROOT)}, {W} x {H}, {spp} spp, max_depth {max_depth}")
    print(header)
    print("-" * len(header))
    for row in rows:
        print(f"{row.name:<14} {row.compile:>10.3f} {row.execute * 1e3:>11.2f} "
              f"{row.samples_per_second / 1e6:>11.3f}   {row.compile_note}")


def main(argv=None) -> int:
    import _timing

    return _timing.with_fresh_kernel_cache(run, parse_args(argv))


def run(args: argparse.Namespace, cache_dir: str | None) -> int:
    import rtref  # noqa: I001 - before drjit and mitsuba: selects a working libLLVM

    import drjit as dr
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from mitsuba_dict import path_integrator, to_mitsuba_dict

    W, H, spp, D = args.width, args.height, args.spp, args.max_depth
    scene = rtref.load(SCENE)
    print(f"Dr.Jit {dr.__version__}, Mitsuba {mi.__version__} ({mi.variant()}), "
          f"{os.cpu_count()} CPU threads; kernel cache: "
          f"{'fresh temporary folder' if cache_dir else '~/.drjit (may hit)'}")

    rtref_row, rtref_first_wall, a = bench_rtref(scene, W, H, spp, D, args.repeats)
    mitsuba_row, b = bench_mitsuba(to_mitsuba_dict(scene, W, H, spp, path_integrator(D)),
                                   W, H, spp, args.repeats)
    print_table([rtref_row, mitsuba_row], W, H, spp, D)

    ratio = rtref_row.samples_per_second / mitsuba_row.samples_per_second
    print(f"\nrtref first render_result call: {rtref_first_wall:.3f} s wall (device build "
          f"included), of which {rtref_row.compile:.3f} s compiling")
    verdict = "MET" if ratio >= GOAL_RATIO else "NOT MET"
    print(f"rtref / Mitsuba samples/s: {ratio:.2f} (goal >= {GOAL_RATIO:g}): {verdict}")

    fmt = lambda v: " ".join(f"{x:.5f}" for x in v)  # noqa: E731
    print(f"\nsanity check, the warm-up images (seed 0, {spp} spp each):")
    print(f"  image mean RGB: rtref {fmt(a.mean(axis=(0, 1)))}, "
          f"Mitsuba {fmt(b.mean(axis=(0, 1)))}")
    print(f"  mean |difference| {abs(a - b).mean():.5f} (noise of both; the statistical "
          f"comparison is tests/test_path_mitsuba.py)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
