"""Report section: what accuracy costs in time.

For each sweep scene and integrator, a sweep of budgets (spp for the path tracer,
photons for photon mapping, passes for SPPM) records the execution time (wall time
minus Dr.Jit's kernel compilation, which a longer render does not repeat) and the
relMSE against the reference (:func:`rtref.validation.metrics.relmse`, ``eps = 1e-2``).
The reference is Mitsuba's ``path`` at the matrix's high budget; its own noise adds
``mean(var_ref / (ref^2 + eps))`` to every relMSE, which is subtracted (the value is
stated), so the curves show rtref's error alone.

The plot is relMSE against time, log-log, with the least-squares slope: -1 for an
unbiased estimator (relMSE is a variance, falling as 1/time; the RMSE slope would be
-1/2), flattening toward the squared bias for the biased ones. The table gives the time
to reach 1 % relMSE, interpolated in log-log between the two budgets that bracket it
(or extrapolated along the fitted slope, and marked so).

The photon mapper's bias is measured where it is known exactly: the mirror-image
caustic (:mod:`rtref.validation.references`), as the relative bias over the image
(averaged over independent photon maps) against the photon count and the maximum
search radius.
"""

from __future__ import annotations

import math

import numpy as np

from rtref.validation import references as refs
from rtref.validation.context import Context, SectionResult, esc, fmt
from rtref.validation.metrics import RELMSE_EPS, relmse
from rtref.validation.suites import render_options

__all__ = ["convergence", "fit_slope", "time_to"]

TARGET = 0.01  # relMSE


def fit_slope(t: np.ndarray, e: np.ndarray) -> float:
    """Least-squares slope of log(e) against log(t)."""
    ok = (t > 0) & (e > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(t[ok]), np.log(e[ok]), 1)[0])


def time_to(t: np.ndarray, e: np.ndarray, target: float = TARGET) -> tuple[float, str]:
    """Time at which relMSE reaches ``target``: ``(seconds, how)`` with ``how`` one of
    ``interpolated``, ``extrapolated`` or ``never`` (a flat or rising curve)."""
    order = np.argsort(t)
    t, e = t[order], e[order]
    for i in range(len(t) - 1):
        if e[i] >= target >= e[i + 1] and e[i] > 0 and e[i + 1] > 0:
            f = math.log(e[i] / target) / math.log(e[i] / e[i + 1])
            return float(math.exp(math.log(t[i]) + f * math.log(t[i + 1] / t[i]))), \
                "interpolated"
    if e[0] <= target:
        return float(t[0]), "reached at the smallest budget"
    s = fit_slope(t, e)
    if not s < -0.05:
        return float("inf"), "never (the error does not fall)"
    return float(t[-1] * (target / e[-1]) ** (1 / s)), "extrapolated"


def sweeps(quick: bool) -> dict[str, list[int]]:
    if quick:
        # Budgets large enough that the time is tracing, not per-call overhead.
        return {"path": [256, 1024, 4096], "photon": [50_000, 200_000, 800_000],
                "sppm": [2, 8, 32]}
    return {"path": [64, 256, 1024, 4096], "photon": [50_000, 200_000, 800_000, 3_200_000],
            "sppm": [2, 8, 32, 128]}


SWEEP_SCENES_QUICK = ("cornell-diffuse",)
SWEEP_SCENES_FULL = ("cornell-diffuse", "glass-under-area-light", "bench-path")


def _reference(ctx: Context, name: str):
    """The matrix's Mitsuba reference, rendered here if the matrix did not run."""
    hit = ctx.cache.get(("matrix-ref", name))
    if hit is not None:
        return hit
    from rtref.rendering import resolve_options
    from rtref.validation.matrix import _scene

    scene = _scene(name)
    b = ctx.budget
    depth = resolve_options(scene).max_depth
    ref = ctx.mitsuba(scene, name, b.width, b.height, b.ref_spp, b.ref_replicas, depth)
    ctx.cache[("matrix-ref", name)] = (scene, ref, depth)
    return ctx.cache[("matrix-ref", name)]


def convergence(ctx: Context) -> SectionResult:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    b = ctx.budget
    quick = b.name == "quick"
    names = SWEEP_SCENES_QUICK if quick else SWEEP_SCENES_FULL
    summary: dict = {"target_relmse": TARGET, "scenes": {}}
    html = []
    for name in names:
        scene, ref, depth = _reference(ctx, name)
        floor = float(np.mean(ref.var / (ref.mean**2 + RELMSE_EPS)))
        fig, ax = plt.subplots(figsize=(4.2, 3.2))
        rows, per = [], {}
        for integ, budgets in sweeps(quick).items():
            t, e = [], []
            for n in budgets:
                opts = render_options(ctx, integ, {"max_depth": depth}, b.width, b.height,
                                      seed=7)
                key = {"path": "spp", "photon": "photons", "sppm": "spp"}[integ]
                opts[key] = n
                ctx.log(f"convergence {name} / {integ} {key}={n}")
                # A first render of the smallest budget compiles the kernels.
                if n == budgets[0]:
                    ctx.rtref(scene, **{**opts, "seed": 99})
                est, timing = ctx.rtref(scene, **opts)
                t.append(timing["execute"])
                e.append(max(relmse(est.mean, ref.mean) - floor, 1e-12))
            t, e = np.asarray(t), np.asarray(e)
            slope = fit_slope(t, e)
            tt, how = time_to(t, e)
            per[integ] = {"budgets": budgets, "seconds": t.tolist(), "relmse": e.tolist(),
                          "slope": slope, "time_to_1pct": tt, "how": how}
            ax.loglog(t, e, "o-", label=f"{integ} (slope {slope:.2f})")
            rows.append(f"<tr><td>{esc(integ)}</td><td>{esc(budgets)}</td>"
                        f"<td>{esc(', '.join(f'{x:.3g}' for x in t))}</td>"
                        f"<td>{esc(', '.join(f'{x:.2e}' for x in e))}</td>"
                        f"<td>{fmt(slope)}</td><td>{fmt(tt)} s ({esc(how)})</td></tr>")
        ax.axhline(TARGET, color="grey", ls=":", lw=1)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("execution time [s] (wall minus JIT compile)")
        ax.set_ylabel("relMSE vs Mitsuba")
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=7)
        src = ctx.figure(f"conv-{name}", fig)
        summary["scenes"][name] = {"reference_relmse_floor": floor, "integrators": per}
        html.append(
            f"<h3>{esc(name)}</h3><div class='row'><img src='{esc(src)}' width='340'>"
            f"<table><tr><th>integrator</th><th>budgets</th><th>seconds</th>"
            f"<th>relMSE</th><th>slope</th><th>time to 1 % relMSE</th></tr>"
            + "".join(rows) + f"</table></div><p>Reference noise subtracted from "
            f"relMSE: {floor:.2e}.</p>")
    bias_html, bias = photon_bias(ctx)
    summary["photon_bias"] = bias
    body = ("<p>relMSE (eps = 1e-2) against time, log-log: the slope is -1 for an "
            "unbiased estimator (relMSE is a variance: 1/time; RMSE would fall as "
            "time^-1/2).</p>" + "".join(html) + bias_html)
    return SectionResult("convergence", "What accuracy costs in time", body, summary, [])


def photon_bias(ctx: Context) -> tuple[str, dict]:
    """Photon mapping's relative bias on the mirror-image caustic against the photon
    count (radius fixed) and the radius (photons fixed)."""
    import matplotlib.pyplot as plt

    import rtref

    quick = ctx.budget.name == "quick"
    case = refs.CASES["mirror-image"]
    scene = rtref.loads(case.xml)
    W, H = ctx.budget.width, ctx.budget.height
    exact, _ = case.exact("photon", W, H)
    direct, _ = case.exact("path", W, H)
    caustic = (exact - direct).sum(axis=-1) > 0  # pixels the mirror image lights
    seeds = 3 if quick else 6
    counts = [25_000, 100_000, 400_000] if quick else [25_000, 100_000, 400_000, 1_600_000]
    radii = [0.05, 0.1, 0.2, 0.4]

    def bias(photons: int, radius: float) -> float:
        vals = []
        for s in range(seeds):
            ctx.log(f"photon bias: photons={photons} radius={radius} seed {s}")
            est, _ = ctx.rtref(scene, integrator="photon", photons=photons, radius=radius,
                               width=W, height=H, spp=ctx.budget.spp, seed=50 + s,
                               aa="stochastic", max_depth=8)
            m = caustic[..., None]
            vals.append(float(np.sum((est.mean - exact) * m) / np.sum(exact * m)))
        return float(np.mean(vals)), float(np.std(vals, ddof=1) / math.sqrt(len(vals)))

    count_pairs = [bias(n, 0.1) for n in counts]
    radius_pairs = [bias(100_000, r) for r in radii]
    by_count = [b for b, _ in count_pairs]
    by_radius = [b for b, _ in radius_pairs]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(6.4, 2.6))
    a1.errorbar(counts, np.asarray(by_count) * 100,
                yerr=[100 * e for _, e in count_pairs], fmt="o-")
    a1.set_xscale("log")
    a1.set_xlabel("photons (radius 0.1)")
    a1.set_ylabel("bias in the caustic region [%]")
    a2.errorbar(radii, np.asarray(by_radius) * 100,
                yerr=[100 * e for _, e in radius_pairs], fmt="o-")
    a2.set_xscale("log")
    a2.set_xlabel("max radius (100k photons)")
    for a in (a1, a2):
        a.axhline(0, color="grey", lw=0.8)
    fig.tight_layout()
    src = ctx.figure("photon-bias", fig)
    data = {"region": "pixels lit by the light's mirror image", "seeds": seeds, "k": 50,
            "by_photons": dict(zip(map(str, counts), count_pairs, strict=True)),
            "by_radius": dict(zip(map(str, radii), radius_pairs, strict=True)),
            "format": "(bias, standard error over seeds)"}
    html = (
        "<h3>Photon mapping's bias on the mirror-image caustic</h3><p>Relative bias "
        "sum(test - exact) / sum(exact) over the pixels the light's mirror image lights, "
        f"mean of {seeds} photon maps, k = 50 photons per estimate (the scene's "
        f"default), {ctx.budget.spp} eye rays per pixel.</p><div class='row'>"
        f"<img src='{esc(src)}' width='480'><table><tr><th>photons</th><th>bias</th></tr>"
        + "".join(f"<tr><td>{n}</td><td>{v:+.2%} &plusmn; {e:.2%}</td></tr>"
                  for n, (v, e) in zip(counts, count_pairs, strict=True))
        + "</table><table><tr><th>radius</th><th>bias</th></tr>"
        + "".join(f"<tr><td>{r}</td><td>{v:+.2%} &plusmn; {e:.2%}</td></tr>"
                  for r, (v, e) in zip(radii, radius_pairs, strict=True))
        + "</table></div>")
    return html, data
