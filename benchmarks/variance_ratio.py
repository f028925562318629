"""How well the film's variance of the mean matches the seed-to-seed spread.

Usage::

    .venv/bin/python benchmarks/variance_ratio.py [--scenes a,b] [--spp 16] [--aa stochastic]
        [--rays 1] [--seeds 24] [--width 32] [--height 24]

For each scene (names in ``scenes/``), renders ``--seeds`` seeds with rtref's path
tracer and prints the variance of the pixel means over the seeds divided by the film's
reported variance (averaged over the seeds): summed over the pixels, and the median of
the per-pixel ratios. 1 means the reported variance is right; below 1 it overstates the
noise (a weaker test), above 1 it understates it (false alarms). The spread's own
relative standard error is about ``sqrt(2 / (seeds - 1))`` per pixel.
"""

from __future__ import annotations

import argparse

import numpy as np

import rtref  # noqa: F401  (before drjit: rtref picks libLLVM)


def ratio(name: str, spp: int, aa: str, rays: int, seeds: int, width: int,
          height: int) -> tuple[float, float]:
    from rtref.rendering.render import render_result
    from rtref.validation.scenes import load_scene

    scene = load_scene(name)
    means, reported = [], []
    for s in range(seeds):
        film = render_result(scene, seed=s, spp=spp, width=width, height=height, aa=aa,
                             rays=rays, integrator="path").film
        means.append(np.asarray(film.image, np.float64))
        reported.append(np.asarray(film.variance, np.float64))
    spread = np.var(means, axis=0, ddof=1)
    rep = np.mean(reported, axis=0)
    lit = rep > 0
    return float(spread[lit].sum() / rep[lit].sum()), float(np.median(spread[lit] / rep[lit]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="cornell-diffuse,4-diffuse,glass-under-area-light,"
                                        "3-highlight")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--aa", default="stochastic")
    ap.add_argument("--rays", type=int, default=1)
    ap.add_argument("--seeds", type=int, default=24)
    ap.add_argument("--width", type=int, default=32)
    ap.add_argument("--height", type=int, default=24)
    a = ap.parse_args()
    print(f"{a.width}x{a.height}, {a.spp} spp, aa {a.aa}, {a.rays} rays per cell, "
          f"{a.seeds} seeds: seed-to-seed variance / reported variance")
    for name in a.scenes.split(","):
        total, median = ratio(name, a.spp, a.aa, a.rays, a.seeds, a.width, a.height)
        print(f"  {name:24s} summed {total:.3f}   median pixel {median:.3f}")


if __name__ == "__main__":
    main()
