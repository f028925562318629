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
