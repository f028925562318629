"""Per-class comparisons of integrators: render each light path class with each
integrator and measure its error against a reference render of the same class, and its
time. Where two integrators disagree on a scene, this says in which class of paths.

Errors (over the whole image, all channels), against the reference ``R`` of the class:

- ``rel_rmse = sqrt(mean((I - R)^2)) / mean(R)``: noise and bias together;
- ``rel_bias = (mean(I) - mean(R)) / mean(R)``: the error of the image's mean (flux);
- ``ref_noise``: the reference's own relative standard error of the mean image (from its
  per-pixel variance of the mean), so that ``rel_bias`` can be read against it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from rtref.rendering.render import render_result


@dataclass
class ClassResult:
    paths: str
    integrator: str
    time_s: float  # wall time of the whole render (photon pass, compilation included)
    compile_s: float
    mean: float  # mean of the image (all pixels and channels)
    ref_mean: float
    rel_rmse: float
    rel_bias: float
    ref_noise: float
    options: dict = field(default_factory=dict)

    def row(self) -> str:
        return (f"| {self.paths} | {self.integrator} | {self.time_s:.2f} | "
                f"{self.compile_s:.2f} | {self.mean:.5f} | {self.ref_mean:.5f} | "
                f"{self.rel_rmse:.4f} | {self.rel_bias:+.4f} | {self.ref_noise:.4f} |")


HEADER = ("| paths | integrator | time [s] | compile [s] | mean | reference mean | "
          "rel. RMSE | rel. bias | reference noise |\n|---|---|---|---|---|---|---|---|---|")


def per_class_comparison(scene, integrators, classes, reference=("path", {"spp": 256}),
                         integrator_options=None, seed: int = 0, **options):
    """Render every class of ``classes`` (light path expressions) with every integrator
    of ``integrators`` and compare with a reference render of that class.

    Parameters
    ----------
    scene : rtref.scene.description.Scene
    integrators : iterable of str
        e.g. ``("path", "photon")``.
    classes : iterable of str
        e.g. ``("LDE", "LDDE", "LDDD+E")``; disjoint classes make the table a
        decomposition of the error.
    reference : (str, dict)
        The reference integrator and its options (a longer render, another seed).
    integrator_options : dict of str -> dict, optional
        Options per integrator (e.g. ``{"photon": {"photons": 200000}}``).
    seed : int
        Seed of the compared renders; the reference uses ``seed + 1000003``.
    **options
        Options common to every render (width, height, spp, max_depth, ...).

    Returns
    -------
    list of ClassResult
        One per (class, integrator), classes outer.
    """
    integrator_options = integrator_options or {}
    ref_name, ref_opts = reference
    out = []
    for paths in classes:
        ref = render_result(scene, integrator=ref_name, paths=paths, seed=seed + 1000003,
                            **{**options, **ref_opts})
        R = np.asarray(ref.film.image, dtype=np.float64)
        Rvar = np.asarray(ref.film.variance, dtype=np.float64)
        ref_mean = float(R.mean())
        denom = ref_mean if ref_mean > 0 else 1.0
        ref_noise = math.sqrt(float(Rvar.sum())) / R.size / denom
        for name in integrators:
            opts = {**options, **integrator_options.get(name, {})}
            t0 = time.perf_counter()
            res = render_result(scene, integrator=name, paths=paths, seed=seed, **opts)
            wall = time.perf_counter() - t0  # with the photon pass and compilation
            img = np.asarray(res.film.image, dtype=np.float64)
            t = res.film.timing
            out.append(ClassResult(
                paths, name, wall, t.compile, float(img.mean()), ref_mean,
                math.sqrt(float(((img - R) ** 2).mean())) / denom,
                (float(img.mean()) - ref_mean) / denom, ref_noise, opts))
    return out


def table(results) -> str:
    """The results as a Markdown table."""
    return "\n".join([HEADER] + [r.row() for r in results])


def main(argv=None) -> int:
    """``python -m rtref.lpe.compare [SCENE]``: path tracing against photon mapping per
    class on the Cornell box (the validation report's table)."""
    import argparse
    import warnings

    import rtref

    ap = argparse.ArgumentParser(description=main.__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default="scenes/cornell-diffuse.xml")
    ap.add_argument("--classes", default="LE,LDE,LDDE,LDDD+E")
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--ref-spp", type=int, default=1024)
    ap.add_argument("--photons", type=int, default=200_000)
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=96)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    results = per_class_comparison(
        rtref.load(args.scene), ("path", "photon"), args.classes.split(","),
        reference=("path", {"spp": args.ref_spp}),
        integrator_options={"photon": {"photons": args.photons, "k": 50, "radius": 0.1}},
        width=args.width, height=args.height, spp=args.spp, max_depth=8)
    print(table(results))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
