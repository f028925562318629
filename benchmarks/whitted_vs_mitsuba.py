"""rtref's Whitted integrator against Mitsuba 3's ``direct`` integrator, same scene, same run.

Usage::

    .venv/bin/python benchmarks/whitted_vs_mitsuba.py [--width 256] [--height 192]
        [--spp 16] [--repeats 5] [--check-spp 64] [--disk-cache]

The scene is ``scenes/bench-diffuse.xml``: matte spheres on a matte floor, two point
lights, black background. There both integrators estimate the same thing, direct
illumination from point lights, so their images must agree (the sanity check at the end)
and their speeds can be compared.

What is measured, per renderer, in this one process (both on Dr.Jit's LLVM backend):

- **compile**: a warm-up render first. rtref: ``film.timing.compile`` of that render
  (Dr.Jit's code generation + LLVM time from the kernel history). Mitsuba: the warm-up
  render's time minus the median steady time (its kernel-history compile time is shown
  beside it as a cross-check).
- **execute**: the median over ``--repeats`` renders of the wall time from the start of
  the render to ``dr.sync_thread()``. Scene loading (``rtref``'s device build,
  ``mi.load_dict``) is outside the clock for both.
- **samples/s**: camera rays per second, ``W * H * spp / execute``. rtref's Whitted at
  ``aa=none`` traces one ray through each pixel centre (spp = 1).

By default Dr.Jit's on-disk kernel cache is pointed at a fresh temporary folder (``HOME``
is set before Dr.Jit starts), so that "compile" is real compilation and not a cache load;
``--disk-cache`` keeps the user's ``~/.drjit`` instead.

Fair settings for Mitsuba (decided here): with point lights only, BSDF samples can never
hit a light, so ``bsdf_samples = 0`` loses nothing, and ``emitter_samples = 1`` (one
shadow ray per camera ray, to one light chosen at random) is Mitsuba's least work per
camera ray. That configuration is the baseline of the goal, the most favourable to
Mitsuba. rtref's Whitted traces one shadow ray per light (two here), so the table also
shows Mitsuba with ``emitter_samples = 2`` (the same ray count) and with its defaults
(``shading_samples = 1``: one emitter and one BSDF sample). The independent sampler and
a box filter are used throughout (rtref has no pixel filter). Mitsuba is timed at spp 1
(the same camera rays as rtref's render) and at ``--spp`` (its launch overhead amortised).

Goal: rtref Whitted ``aa=none`` >= 2x the fastest Mitsuba row's samples/s, and rtref's
kernel compilation < 2 s.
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
SCENE = ROOT / "scenes" / "bench-diffuse.xml"
GOAL_RATIO = 2.0
GOAL_COMPILE_S = 2.0


@dataclass
class Row:
    name: str
    spp: int
    compile: float  # seconds
    compile_note: str
    execute: float  # median steady render, seconds
    samples: int  # camera rays per render

    @property
    def samples_per_second(self) -> float:
        return self.samples / self.execute


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--width", type=int, default=256)
    p.add_argument("--height", type=int, default=192)
    p.add_argument("--spp", type=int, default=16, help="Mitsuba's samples per pixel")
    p.add_argument("--repeats", type=int, default=5, help="timed renders after warm-up")
    p.add_argument("--check-spp", type=int, default=64,
                   help="spp of both renderers for the image-difference sanity check")
    p.add_argument("--disk-cache", action="store_true",
                   help="use the user's ~/.drjit kernel cache (compile = cache load)")
    return p.parse_args(argv)


def bench_rtref(scene, W: int, H: int, repeats: int, aa: str = "none",
                spp: int = 1) -> tuple[Row, float]:
    """rtref Whitted: (row, wall time of the whole first ``render_result`` call, device
    build included)."""
    from rtref.rendering.render import render_result

    def once():
        return render_result(scene, integrator="whitted", aa=aa, spp=spp, width=W,
                             height=H, seed=0).film.timing

    t0 = time.perf_counter()
    first = once()
    first_call = time.perf_counter() - t0
    steady = [once().wall for _ in range(repeats)]
    note = f"history, {first.kernels} kernels"
    return Row(f"rtref whitted aa={aa}", first.samples // (W * H), first.compile, note,
               statistics.median(steady), first.samples), first_call


def bench_mitsuba(base: dict, name: str, integrator: dict, W: int, H: int, spp: int,
                  repeats: int) -> Row:
    """Mitsuba: warm-up render, then the median of ``repeats`` (seeds differ; the seed is
    opaque to Dr.Jit in Mitsuba 3.9, so the kernel is reused)."""
    import drjit as dr
    import mitsuba as mi

    scene = mi.load_dict({**base, "integrator": integrator})

    def once(seed: int) -> float:
        t0 = time.perf_counter()
        img = mi.render(scene, spp=spp, seed=seed)
        dr.eval(img)
        dr.sync_thread()
        return time.perf_counter() - t0

    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history_clear()
    first = once(0)
    history = dr.kernel_history()
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    jit_compile = sum(k.get("codegen_time", 0) + k.get("backend_time", 0)
                      for k in history) / 1e3
    hits = sum(1 for k in history if k.get("cache_hit"))
    steady = statistics.median(once(1 + i) for i in range(repeats))
    note = f"history {jit_compile:.3f} s, {len(history)} kernels, {hits} cached"
    return Row(name, spp, max(first - steady, 0.0), note, steady, W * H * spp)


def sanity_check(scene, base_factory, W: int, H: int, spp: int) -> dict:
    """Both at ``spp`` with a box filter: mean absolute difference and image means."""
    import drjit as dr
    import mitsuba as mi
    import numpy as np

    from rtref.rendering.render import render_result

    r = render_result(scene, integrator="whitted", aa="stochastic", spp=spp, width=W,
                      height=H, seed=0).film
    a = np.asarray(r.image, dtype=np.float64)
    d = base_factory(spp)
    d["integrator"] = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}
    img = mi.render(mi.load_dict(d), spp=spp, seed=0)
    dr.eval(img)
    b = np.asarray(img, dtype=np.float64)
    return {"mad": float(np.abs(a - b).mean()), "mean_rtref": a.mean(axis=(0, 1)),
            "mean_mitsuba": b.mean(axis=(0, 1)), "max_abs": float(np.abs(a - b).max())}


def print_table(rows: list[Row], W: int, H: int) -> None:
    header = (f"{'renderer':<44} {'spp':>4} {'compile s':>10} {'execute ms':>11} "
              f"{'Msamples/s':>11} {'rtref/this':>11}   compile detail")
    # rtref/this: rtref Whitted aa=none's samples/s over this row's.
    print(f"\nscene {SCENE.relative_to(ROOT)}, {W} x {H}")
    print(header)
    print("-" * len(header))
    ref = rows[0].samples_per_second
    for row in rows:
        print(f"{row.name:<44} {row.spp:>4} {row.compile:>10.3f} {row.execute * 1e3:>11.2f} "
              f"{row.samples_per_second / 1e6:>11.2f} {ref / row.samples_per_second:>11.2f}"
              f"   {row.compile_note}")


def main(argv=None) -> int:
    import _timing

    return _timing.with_fresh_kernel_cache(run, parse_args(argv))


def run(args: argparse.Namespace, cache_dir: str | None) -> int:
    import rtref  # noqa: I001 - before drjit and mitsuba: selects a working libLLVM

    import drjit as dr
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from mitsuba_dict import to_mitsuba_dict

    W, H = args.width, args.height
    scene = rtref.load(SCENE)
    print(f"Dr.Jit {dr.__version__}, Mitsuba {mi.__version__} ({mi.variant()}), "
          f"{os.cpu_count()} CPU threads; kernel cache: "
          f"{'fresh temporary folder' if cache_dir else '~/.drjit (may hit)'}")

    rtref_row, rtref_first_wall = bench_rtref(scene, W, H, args.repeats)
    rows = [rtref_row]
    configs = [
        ("mitsuba direct emitter=1 bsdf=0", {"emitter_samples": 1, "bsdf_samples": 0}, 1),
        ("mitsuba direct emitter=1 bsdf=0", {"emitter_samples": 1, "bsdf_samples": 0},
         args.spp),
        ("mitsuba direct emitter=2 bsdf=0", {"emitter_samples": 2, "bsdf_samples": 0},
         args.spp),
        ("mitsuba direct default (shading_samples=1)", {}, args.spp),
    ]
    for name, params, spp in configs:
        base = to_mitsuba_dict(scene, W, H, spp)
        rows.append(bench_mitsuba(base, name, {"type": "direct", **params}, W, H, spp,
                                  args.repeats))
    # Informational: rtref's throughput when a render has as many camera rays as
    # Mitsuba's --spp rows (jittered rays, the film's variance accumulation included).
    rows.append(bench_rtref(scene, W, H, args.repeats, aa="stochastic", spp=args.spp)[0])
    print_table(rows, W, H)

    mitsuba_rows = [r for r in rows if r.name.startswith("mitsuba")]
    matched = mitsuba_rows[0]
    fastest = max(mitsuba_rows, key=lambda r: r.samples_per_second)
    print(f"\nrtref first render_result call: {rtref_first_wall:.3f} s wall (device build "
          f"included), of which {rtref_row.compile:.3f} s compiling")
    for label, other in (("same camera rays per render", matched),
                         ("fastest Mitsuba row", fastest)):
        ratio = rtref_row.samples_per_second / other.samples_per_second
        print(f"goal rtref aa=none / Mitsuba samples/s >= {GOAL_RATIO:g}, vs {label} "
              f"('{other.name}', spp {other.spp}): {ratio:.2f} "
              f"{'MET' if ratio >= GOAL_RATIO else 'NOT MET'}")
    print(f"goal rtref kernel compilation < {GOAL_COMPILE_S:g} s: {rtref_row.compile:.3f} s "
          f"{'MET' if rtref_row.compile < GOAL_COMPILE_S else 'NOT MET'}")

    check = sanity_check(scene, lambda spp: to_mitsuba_dict(scene, W, H, spp), W, H,
                         args.check_spp)
    fmt = lambda v: " ".join(f"{x:.5f}" for x in v)  # noqa: E731
    print(f"\nsanity check, rtref whitted aa=stochastic vs Mitsuba direct (emitter=1 "
          f"bsdf=0), both {args.check_spp} spp, box filter:")
    print(f"  mean |difference| {check['mad']:.5f}, max |difference| {check['max_abs']:.4f}")
    print(f"  image mean RGB: rtref {fmt(check['mean_rtref'])}, "
          f"Mitsuba {fmt(check['mean_mitsuba'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
