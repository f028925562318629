"""Shared by the benchmark scripts: time per camera ray of a render."""

from __future__ import annotations

import statistics


def time_per_sample(scene, width: int, height: int, repeats: int, **options) -> float:
    """Median wall time per camera ray [s] over ``repeats`` renders, after a warm-up
    render (which compiles); Whitted at ``aa=none`` unless ``options`` say otherwise."""
    from rtref.rendering import render_result

    options = {"integrator": "whitted", "aa": "none", **options}

    def once():
        r = render_result(scene, width=width, height=height, **options)
        return r.film.timing.wall / r.film.timing.samples

    once()
    return statistics.median(once() for _ in range(repeats))


def marginal_cost(scene, sizes: list[tuple[int, int]], repeats: int,
                  **options) -> tuple[float, float]:
    """The cost of one more camera ray [s] and the fixed cost of a render [s]: the
    least-squares line through the shortest wall time of ``repeats`` renders at each of
    ``sizes`` (after a warm-up render at each), against their sample counts. The
    shortest, not the median: other work on the machine only ever adds time, and the
    slope of medians moved by 10% between runs here.

    A render's wall time includes work that does not grow with the samples: tracing the
    kernel in Python and looking it up in the cache (0.5-1 ms here, more for a bigger
    kernel), and launching it. At 512 x 384 that is a third of a plain sphere's render,
    so wall time per sample at one size mixes the two; the slope is the per-sample cost.
    """
    import numpy as np

    from rtref.rendering import render_result

    options = {"integrator": "whitted", "aa": "none", **options}
    n, t = [], []
    for w, h in sizes:
        render_result(scene, width=w, height=h, **options)  # warm-up: compiles
        n.append(w * h)
        t.append(min(render_result(scene, width=w, height=h, **options).film.timing.wall
                     for _ in range(repeats)))
    slope, intercept = np.polyfit(np.array(n, float), np.array(t), 1)
    return float(slope), float(intercept)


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
