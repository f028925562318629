"""What frozen passes save: a film's passes replayed (``dr.freeze``) against traced one by
one, the same renders in one run.

Usage::

    .venv/bin/python benchmarks/frozen_passes.py [--repeats 5]

A film of ``spp`` samples per pixel runs in passes (``rtref.rendering.driver.pass_sizes``:
8 where ``spp`` allows). Traced, each pass runs the integrator's Python again to build
the kernel Dr.Jit then finds in its cache; frozen (``rtref.rendering.film``), the first
pass of each sample count records its kernels and the others replay them. Both give the
same image bit for bit (``tests/test_film.py``).

Per row (a scene and its options; 48 x 32 at 16 spp is the validation suite's size):
the median wall time of ``--repeats`` films of each kind, taken in turns, after a warm
render of each (so neither compiles); their ratio; and how often the estimator was
traced in one film of each kind. The photon map's build is outside the clock (it is
the same for both). No goal: the figure says how much of a render was tracing.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CORNELL = "scenes/11-cornell-area.xml"
ROWS = [
    (CORNELL, {"integrator": "path", "spp": 16, "width": 48, "height": 32}),
    (CORNELL, {"integrator": "photon", "spp": 16, "width": 48, "height": 32,
               "photons": 20_000}),
    (CORNELL, {"integrator": "whitted", "spp": 16, "width": 48, "height": 32}),
    ("scenes/10-photon-caustic.xml", {"spp": 16, "width": 48, "height": 32}),
    ("scenes/meshes/cornell-mesh.xml", {"integrator": "path", "spp": 16, "width": 48,
                                        "height": 32}),
    ("scenes/bench-path.xml", {"integrator": "path", "spp": 64, "width": 256,
                               "height": 192}),
]


def _films(path: str, options: dict):
    """``film(freeze, seed, calls)``: a film of the scene at ``path`` with ``options``
    through ``render_film`` (the photon map built once, outside)."""
    import rtref
    from rtref.device.scene import build
    from rtref.integrators import registry
    from rtref.rendering.driver import CameraSamples
    from rtref.rendering.film import render_film
    from rtref.rendering.options import resolve_options
    from rtref.rendering.render import choose_integrator

    scene = rtref.load(ROOT / path)
    opts = resolve_options(scene, None, **options)
    dev = build(scene, opts.width, opts.height)
    name = choose_integrator(opts.integrator, dev.effects)
    integ = registry.get(name)(opts, None)
    integ.prepare(dev)

    def film(freeze: bool, seed: int, calls: list | None = None):
        def radiance(*args):
            if calls is not None:
                calls.append(1)
            return integ.sample(*args)

        samples = CameraSamples.of(dev, integ.options, integ.spp)
        samples = CameraSamples(samples.camera, samples.aa, samples.plots, samples.rays,
                                samples.spp, seed)
        return render_film(dev, radiance, samples, freeze=freeze)

    return name, film


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)

    from rtref.rendering.driver import pass_sizes

    print(f"{'scene':<32} {'integrator':<10} {'size':>12} {'passes':>6} {'frozen ms':>10} "
          f"{'traced ms':>10} {'ratio':>6} {'traces':>7}")
    for path, options in ROWS:
        name, film = _films(path, options)
        walls = {True: [], False: []}
        traces = {}
        for freeze in (True, False):
            traces[freeze] = []
            film(freeze, 0, traces[freeze])  # warm: compiles, or loads the cache
        for i in range(args.repeats):
            for freeze in (True, False):
                t0 = time.perf_counter()
                film(freeze, 1 + i)
                walls[freeze].append(time.perf_counter() - t0)
        a, b = (statistics.median(walls[f]) for f in (True, False))
        size = f"{options['width']}x{options['height']}x{options['spp']}"
        print(f"{Path(path).name:<32} {name:<10} {size:>12} "
              f"{len(pass_sizes(options['spp'])):>6} {1e3 * a:>10.1f} {1e3 * b:>10.1f} "
              f"{a / b:>6.2f} {len(traces[True]):>3}/{len(traces[False]):<3}", flush=True)


if __name__ == "__main__":
    main()
