"""Shared by the benchmark scripts: time per camera ray of a render."""

from __future__ import annotations

import statistics


def time_per_sample(scene, width: int, height: int, repeats: int, **options) -> float:
    """Median wall time per camera ray [s] over ``repeats`` renders, after a warm-up
    render (which compiles); Whitted at ``aa=none`` unless ``options`` say otherwise."""
    from rtref.rendering.render import render_result

    options = {"integrator": "whitted", "aa": "none", **options}

    def once():
        r = render_result(scene, width=width, height=height, **options)
        return r.film.timing.wall / r.film.timing.samples

    once()
    return statistics.median(once() for _ in range(repeats))


def marginal_costs(scenes: dict, sizes: list[tuple[int, int]], repeats: int,
                   **options) -> dict:
    """``{name: (cost of one more camera ray [s], fixed cost of a render [s])}`` for
    each scene: the least-squares line through the shortest wall time of ``repeats``
    renders at each of ``sizes`` (after a warm-up render of each), against their sample
    counts. The shortest, not the median: other work on the machine only ever adds time.
    The scenes take turns, one render each, so that a slow spell of the machine falls on
    all of them; the slope of medians of one scene at a time moved by 10% between runs.

    A render's wall time includes work that does not grow with the samples: tracing the
    kernel in Python and looking it up in the cache (0.5-1 ms here, more for a bigger
    kernel), and launching it. At 512 x 384 that is a third of a plain sphere's render,
    so wall time per sample at one size mixes the two; the slope is the per-sample cost.
    """
    import numpy as np

    from rtref.rendering.render import render_result

    options = {"integrator": "whitted", "aa": "none", **options}

    def wall(scene, w, h):
        return render_result(scene, width=w, height=h, **options).film.timing.wall

    for scene in scenes.values():
        for w, h in sizes:
            wall(scene, w, h)  # warm-up: compiles
    best = {(name, size): float("inf") for name in scenes for size in sizes}
    for _ in range(repeats):
        for name, scene in scenes.items():
            for size in sizes:
                best[name, size] = min(best[name, size], wall(scene, *size))
    n = np.array([w * h for w, h in sizes], float)
    out = {}
    for name in scenes:
        slope, intercept = np.polyfit(n, np.array([best[name, size] for size in sizes]), 1)
        out[name] = (float(slope), float(intercept))
    return out


def with_fresh_kernel_cache(run, args) -> int:
    """``run(args, cache_dir)`` with ``HOME`` pointed at a new folder, so that Dr.Jit
    (which keeps compiled kernels in ``$HOME/.drjit``) really compiles in the warm-up
    render; unless ``args.disk_cache``. Must be called before Dr.Jit is imported."""
    import os
    import shutil
    import tempfile

    cache_dir = None
    if not args.disk_cache:
        cache_dir = tempfile.mkdtemp(prefix="rtref-bench-")
        os.environ["HOME"] = cache_dir
    try:
        return run(args, cache_dir)
    finally:
        if cache_dir is not None:
            shutil.rmtree(cache_dir, ignore_errors=True)


def mitsuba_time_per_sample(mitsuba_scene, spp: int, repeats: int) -> float:
    """Median wall time per camera ray [s] of ``mi.render`` over ``repeats`` renders
    (seeds 1, 2, ...) after a warm-up render (seed 0, which compiles), from the call to
    ``dr.sync_thread()``: the counterpart of :func:`time_per_sample` for Mitsuba."""
    import time

    import drjit as dr
    import mitsuba as mi

    size = mitsuba_scene.sensors()[0].film().size()
    n = int(size[0]) * int(size[1]) * spp

    def once(seed):
        t0 = time.perf_counter()
        dr.eval(mi.render(mitsuba_scene, spp=spp, seed=seed))
        dr.sync_thread()
        return (time.perf_counter() - t0) / n

    once(0)
    return statistics.median(once(seed) for seed in range(1, repeats + 1))
