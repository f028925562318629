"""relMSE against time: photon mapping and SPPM against the path tracer.

Usage::

    .venv/bin/python benchmarks/photon_vs_path.py [--scene scenes/cornell-diffuse.xml]
        [--width 96] [--height 72] [--ref-spp 4096]

The reference is the path tracer at ``--ref-spp`` (for the caustic scene, where the path
tracer cannot see the caustic, SPPM with many passes is the reference: ``--ref sppm``).
Each row renders once and prints wall time and relMSE = mean((I - R)^2 / (R^2 + 1e-2)),
averaged over pixels and channels (the 1e-2 keeps dark pixels from dominating).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import rtref  # before drjit: picks a working libLLVM

ROOT = Path(__file__).resolve().parent.parent


def render(scene, args, **options):
    from rtref.rendering.render import render_result

    r = render_result(scene, width=args.width, height=args.height, seed=1, **options)
    return np.asarray(r.film.image), r.film.timing.wall


def relmse(img, ref):
    return float(np.mean((img - ref) ** 2 / (ref**2 + 1e-2)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", type=Path, default=ROOT / "scenes" / "cornell-diffuse.xml")
    ap.add_argument("--width", type=int, default=96)
    ap.add_argument("--height", type=int, default=72)
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--ref", choices=("path", "sppm"), default="path")
    ap.add_argument("--max-depth", type=int, default=6)
    args = ap.parse_args(argv)
    scene = rtref.load(args.scene)
    md = args.max_depth
    if args.ref == "path":
        ref, t = render(scene, args, integrator="path", spp=args.ref_spp, max_depth=md)
    else:
        ref, t = render(scene, args, integrator="sppm", spp=256, photons=200_000,
                        radius=0.2, max_depth=md)
    print(f"{args.scene.name} {args.width}x{args.height}, max_depth {md}; reference "
          f"{args.ref} ({t:.1f} s)")
    print(f"{'integrator':28s} {'time s':>8s} {'relMSE':>10s}")
    rows = [("path", dict(integrator="path", spp=s)) for s in (16, 64, 256)]
    rows += [("photon", dict(integrator="photon", spp=4, photons=n, k=50, radius=0.3))
             for n in (100_000, 400_000, 1_600_000)]
    rows += [("sppm", dict(integrator="sppm", spp=p, photons=100_000, radius=0.25))
             for p in (8, 32, 64)]
    for name, opts in rows:
        render(scene, args, max_depth=md, **{**opts, "spp": 1} if name == "path" else
               {**opts})  # warm-up: compile once
        img, t = render(scene, args, max_depth=md, **opts)
        label = f"{name} " + ", ".join(f"{k}={v}" for k, v in opts.items() if k != "integrator")
        print(f"{label:28s} {t:8.2f} {relmse(img, ref):10.5f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
