"""Report section: light path classes and what pruning saves.

Per light-path class, path tracing against photon mapping on the
Cornell box (error and time per class against a longer path-traced render of the same
class, :func:`rtref.lpe.compare.per_class_comparison`); the check that the disjoint
classes sum to the whole image; and what pruning saves (kernel compile time and render
time of scenes as rtref compiles them against the same scenes with every lobe compiled,
and ``--paths LDE`` pruned against unpruned).
"""

from __future__ import annotations

import statistics
from dataclasses import replace

import numpy as np

from rtref.validation.context import SectionResult, Verdict, fmt
from rtref.validation.scenes import SCENES
from rtref.validation.stated_power import state_power
from rtref.validation.verdict_table import table

CLASSES = ("LE", "LDE", "LDDE", "LDDD+E")  # disjoint, together L D* E: the whole box
ALL_LOBES = dict(diffuse=True, phong=True, schlick=True, mirror=True, dielectric=True)


def _render(scene, all_lobes: bool = False, **opts):
    """(compile s, execution s, image); ``all_lobes`` compiles every lobe (the device
    scene's effects switched on), which is what pruning is measured against."""
    from rtref.device import scene as device
    from rtref.rendering.render import render_result

    build = device.build

    def build_all(*a, **k):
        dev = build(*a, **k)
        dev.effects = replace(dev.effects, **ALL_LOBES)
        return dev

    device.build = build_all if all_lobes else build
    try:
        r = render_result(scene, **opts)
    finally:
        device.build = build
    return r.film.timing.compile, r.film.timing.execute, np.asarray(r.film.image)


def _pair(scene, a: dict, b: dict, repeats: int = 5):
    """Compile time, median wall time (kernels compiled) and image of two configurations,
    timed interleaved so that drifts of the machine's load fall on both alike."""
    import time

    first = [_render(scene, **a), _render(scene, **b)]
    walls = ([], [])
    for _ in range(repeats):
        for k, o in enumerate((a, b)):
            t0 = time.perf_counter()
            _render(scene, **o)
            walls[k].append(time.perf_counter() - t0)
    return [(f[0], statistics.median(w), f[2]) for f, w in zip(first, walls, strict=True)]


def light_paths(ctx) -> SectionResult:
    import rtref
    from rtref.lpe.compare import per_class_comparison

    b = ctx.budget
    scene = rtref.load(SCENES / "cornell-diffuse.xml")
    common = dict(width=b.width, height=b.height, max_depth=8)
    ctx.log("light paths: per-class comparison on cornell-diffuse")
    results = per_class_comparison(
        scene, ("path", "photon"), CLASSES, reference=("path", {"spp": 16 * b.spp}),
        integrator_options={"path": {"spp": b.spp},
                            "photon": {"spp": b.spp // 4, "photons": 4 * b.photons}},
        seed=1, **common)
    rows = [[r.paths, r.integrator, fmt(r.time_s), fmt(r.rel_rmse), f"{r.rel_bias:+.4f}",
             fmt(r.ref_noise)] for r in results]
    verdicts = []
    # ---- The classes sum to the whole image (same seed; one sample per lane and pass) ----
    kw = dict(common, integrator="path", spp=8, seed=3)
    parts = sum(np.asarray(rtref.render(scene, paths=c, **kw), dtype=np.float64)
                for c in CLASSES)
    whole = np.asarray(rtref.render(scene, paths="L.*E", **kw), dtype=np.float64)
    err = float(np.abs(parts - whole).max() / max(whole.max(), 1e-30))
    verdicts.append(Verdict("light paths", "classes sum to the image", "path",
                            "pass" if err < 1e-5 else "fail",
                            f"sum over {', '.join(CLASSES)} = L.*E (same samples)",
                            measured={"max_relative_difference": err}))
    # Deterministic: an error of the sum past 1e-5 of the peak fails for sure.
    state_power(verdicts[-1], {"image": 1e-5})
    # ---- What pruning saves ----
    ctx.log("light paths: pruning")
    prune_rows = []
    for name, integrator in (("cornell-diffuse.xml", "path"), ("2-mirror.xml", "whitted")):
        s = rtref.load(SCENES / name)
        opts = dict(width=b.width * 4, height=b.height * 4, integrator=integrator, seed=1,
                    spp=16 if integrator == "whitted" else b.spp)
        if integrator == "whitted":
            opts["aa"] = "super"
        (c_all, w_all, img_all), (c, w, img) = _pair(s, dict(opts, all_lobes=True), opts)
        prune_rows.append([name, integrator, "all", "every lobe", fmt(c_all), fmt(w_all), ""])
        prune_rows.append([name, integrator, "all", "scene's lobes", fmt(c), fmt(w),
                           f"{w_all / w:.2f}x"])
        (c0, w0, img0), (c1, w1, img1) = _pair(s, dict(opts, paths="LDE", prune=False),
                                               dict(opts, paths="LDE"))
        prune_rows.append([name, integrator, "LDE", "no LPE pruning", fmt(c0), fmt(w0), ""])
        prune_rows.append([name, integrator, "LDE", "LPE pruning", fmt(c1), fmt(w1),
                           f"{w0 / w1:.2f}x"])
        same = np.array_equal(img0, img1)
        close = float(np.abs(img_all - img).max() / max(float(img.max()), 1e-30))
        verdicts.append(Verdict("light paths", f"pruning keeps the image ({name})",
                                integrator, "pass" if same and close < 1e-5 else "fail",
                                "LDE pruned = unpruned exactly; scene's lobes = every lobe",
                                measured={"lde_identical": same,
                                          "lobes_max_relative_difference": close}))
        state_power(verdicts[-1], {"image": 1e-5})
        if integrator == "path":
            prune_rows.append([name, integrator, "LDE vs full", "", "", "",
                               f"{w / w1:.2f}x faster"])
    html = (
        "<p>Per light-path class on the Cornell box (everything diffuse, so the classes "
        f"{', '.join(CLASSES)} decompose the image): path tracing at {b.spp} spp and "
        f"photon mapping ({4 * b.photons} photons, {b.spp // 4} eye rays) against a "
        f"{16 * b.spp}-spp path-traced render of the same class. Time includes the "
        "photon pass and kernel compilation.</p>"
        + table(["paths", "integrator", "time [s]", "rel. RMSE", "rel. bias",
                  "reference noise"], rows)
        + "<p>Pruning: kernel compile time and render wall time (median of 5 interleaved "
        "renders, kernels compiled) of each scene as "
        "rtref compiles it against the same scene with every lobe compiled, and "
        "<code>--paths LDE</code> with and without the expression's pruning (Dr.Jit's "
        "on-disk kernel cache may shorten compile times of configurations seen before; "
        "<code>benchmarks/lpe_pruning.py</code> measures them in a fresh cache).</p>"
        + table(["scene", "integrator", "paths", "compiled", "compile [s]", "render [s]",
                  "speed-up"], prune_rows))
    summary = {"classes": [{k: v for k, v in vars(r).items() if k != "options"}
                           for r in results], "pruning": prune_rows}
    return SectionResult("light_paths", "Light path classes and pruning", html, summary,
                         verdicts)
