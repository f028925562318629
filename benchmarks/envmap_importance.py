"""What importance sampling of an environment map gains: rtref's path tracer on
``scenes/mitsuba/envmap-sky.xml`` (a sky with a small sun, some 10^3 times brighter)
with the map sampled by luminance (rtref.device.environment) and uniformly over the
sphere (``IMPORTANCE = False``), at the same samples per pixel.

Prints, per sampler, the mean over pixels of the variance of one sample (the film's
variance estimate times spp), the image's mean (the two must agree within noise) and
the wall time; then the variance ratio uniform / importance (> 1: importance sampling
wins) and the ratio of efficiency (1 / (variance x time)).

Run: PYTHONPATH=src python benchmarks/envmap_importance.py [spp] [repeats]
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import numpy as np

import rtref
from rtref.device import environment
from rtref.rendering.render import render_result

SCENE = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba" / "envmap-sky.xml"


def run(importance: bool, spp: int, seed: int):
    environment.IMPORTANCE = importance
    try:
        t = time.perf_counter()
        film = render_result(scene, integrator="path", spp=spp, seed=seed).film
        wall = time.perf_counter() - t
    finally:
        environment.IMPORTANCE = True
    return (float(np.mean(np.asarray(film.variance)) * film.spp),
            np.asarray(film.image).mean((0, 1)), wall)


if __name__ == "__main__":
    spp = int(sys.argv[1]) if len(sys.argv) > 1 else 64
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = rtref.load(SCENE)
    run(True, 4, 0), run(False, 4, 0)  # compile both
    rows = {True: [], False: []}
    for r in range(repeats):  # alternating, so that a slow spell falls on both
        for importance in (True, False):
            rows[importance].append(run(importance, spp, 100 + r))
    for importance, name in ((True, "importance"), (False, "uniform")):
        var = np.mean([v for v, _, _ in rows[importance]])
        mean = np.mean([m for _, m, _ in rows[importance]], 0)
        wall = np.median([w for _, _, w in rows[importance]])
        print(f"{name:10s}  variance/sample {var:10.4f}  image mean "
              f"{np.array2string(mean, precision=4)}  wall {wall:.3f} s")
    vi = np.mean([v for v, _, _ in rows[True]])
    vu = np.mean([v for v, _, _ in rows[False]])
    ti = np.median([w for _, _, w in rows[True]])
    tu = np.median([w for _, _, w in rows[False]])
    print(f"variance ratio uniform / importance: {vu / vi:.2f}  "
          f"efficiency ratio: {(vu * tu) / (vi * ti):.2f}  ({spp} spp, {repeats} repeats)")
