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
