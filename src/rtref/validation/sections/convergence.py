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
from which relMSE stays below 1 % (:func:`time_to`: interpolated in log-log at the last
crossing, or extrapolated along the fitted slope, and marked so).

Verdicts: the path tracer's relMSE against spp has slope -1 (:func:`slope_test`,
weighted by relMSE's standard errors from its pixels, :func:`relmse_se`);
photon mapping and SPPM pass the consistency test of
:func:`rtref.validation.biased.biased_verdict` (their error falls with the budget as
their bias model says, to the reference).

The photon mapper's bias is measured where it is known exactly: the mirror-image
caustic (:mod:`rtref.validation.references`), as the relative bias over the image
(averaged over independent photon maps) against the photon count and the maximum
search radius.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats as sps

from rtref.validation import biased
from rtref.validation import references as refs
from rtref.validation.context import Context, SectionResult, Verdict, esc, fmt
from rtref.validation.metrics import RELMSE_EPS, relmse
from rtref.validation.options import render_options
from rtref.validation.scenes import loads_scene, scene_reference
from rtref.validation.stated_power import state_power
from rtref.validation.stats import detectable_shift

__all__ = ["convergence", "fit_slope", "relmse_se", "slope_test", "time_to"]

TARGET = 0.01  # relMSE


def fit_slope(t: np.ndarray, e: np.ndarray) -> float:
    """Least-squares slope of log(e) against log(t)."""
    ok = (t > 0) & (e > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(t[ok]), np.log(e[ok]), 1)[0])


def time_to(t: np.ndarray, e: np.ndarray, target: float = TARGET) -> tuple[float, str]:
    """Time from which relMSE stays at or below ``target``: ``(seconds, how)``.

    The crossing is the last one: between the last budget above ``target`` and the next
    (interpolated in log-log), so a curve that dips below and rises again is not said
    to have reached it. ``how`` is ``interpolated``; ``at most (below at every
    budget)`` with the smallest budget's time when no budget is above; ``extrapolated``
    along the fitted slope when the largest budget is still above and the curve falls
    (overall and at its end); else ``never (the error does not fall)``.
    """
    order = np.argsort(t)
    t, e = np.asarray(t, float)[order], np.asarray(e, float)[order]
    above = np.flatnonzero(~(e <= target))  # NaN counts as above
    if above.size == 0:
        return float(t[0]), "at most (below at every budget)"
    i = int(above[-1])
    if i < len(t) - 1:
        if not (e[i] > 0 and e[i + 1] > 0):
            return float(t[i + 1]), "interpolated"
        f = math.log(e[i] / target) / math.log(e[i] / e[i + 1])
        return float(math.exp(math.log(t[i]) + f * math.log(t[i + 1] / t[i]))), \
            "interpolated"
    s = fit_slope(t, e)
    if not (s < -0.05 and len(e) > 1 and e[-1] < e[-2]):
        return float("inf"), "never (the error does not fall)"
    return float(t[-1] * (target / e[-1]) ** (1 / s)), "extrapolated"


def relmse_se(test: np.ndarray, ref: np.ndarray, eps: float = RELMSE_EPS) -> float:
    """Standard error of :func:`relmse`: the pixels' terms (summed over a pixel's
    channels, which share paths) are independent for a path tracer, so it is their
    standard deviation over sqrt(pixels), as a fraction of relMSE's pixel sum."""
    x = ((test - ref) ** 2 / (ref * ref + eps)).reshape(-1, test.shape[-1]).sum(axis=1)
    return float(np.std(x, ddof=1) / math.sqrt(len(x)) / test.shape[-1])


def slope_test(n: np.ndarray, e: np.ndarray, expect: float = -1.0, alpha: float = 0.01,
               se: np.ndarray | None = None) -> dict:
    """Is the log-log slope of ``e`` against the budget ``n`` equal to ``expect``?

    With ``se`` (the standard errors of ``e``, :func:`relmse_se`): weighted least
    squares of ``log e`` on ``log n`` with the known variances ``(se / e)^2``; the
    slope's standard error ``1 / sqrt(sum w (x - xbar_w)^2)``; a z test. Without:
    ordinary least squares and the slope's standard error from the residuals, a t
    test with ``m - 2`` dof (weaker: a bent curve widens its own interval).
    Returns the slope, its standard error, the ``1 - alpha`` interval, the p-value of
    ``slope = expect`` and ``pass`` (p > alpha).
    """
    from scipy import stats as sps

    n, e = np.asarray(n, float), np.asarray(e, float)
    ok = (n > 0) & (e > 0)
    x, y = np.log(n[ok]), np.log(e[ok])
    m = len(x)
    if m < (2 if se is not None else 3):
        return {"slope": float("nan"), "pass": False, "why": f"{m} budgets: too few"}
    if se is not None:
        w = (e[ok] / np.maximum(np.asarray(se, float)[ok], 1e-300)) ** 2
        xb = np.sum(w * x) / np.sum(w)
        b = float(np.sum(w * (x - xb) * (y - np.sum(w * y) / np.sum(w)))
                  / np.sum(w * (x - xb) ** 2))
        s_b = 1.0 / math.sqrt(float(np.sum(w * (x - xb) ** 2)))
        q, p, dof = float(sps.norm.isf(alpha / 2)), None, math.inf
        p = float(2 * sps.norm.sf(abs(b - expect) / s_b))
    else:
        b, a = np.polyfit(x, y, 1)
        r = y - (a + b * x)
        s_b = math.sqrt(float(np.sum(r * r)) / (m - 2) / float(np.sum((x - x.mean()) ** 2)))
        s_b = max(s_b, 1e-12)  # a perfect fit: judged at float precision
        dof = m - 2
        q = float(sps.t.isf(alpha / 2, dof))
        p = float(2 * sps.t.sf(abs(b - expect) / s_b, dof))
    return {"slope": float(b), "se": s_b, "ci": (float(b - q * s_b), float(b + q * s_b)),
            "p_value": p, "dof": dof, "pass": p > alpha}


def sweeps(quick: bool) -> dict[str, list[int]]:
    if quick:
        # Budgets large enough that the time is tracing, not per-call overhead.
        return {"path": [256, 1024, 4096], "photon": [50_000, 200_000, 800_000],
                "sppm": [2, 8, 32]}
    return {"path": [64, 256, 1024, 4096], "photon": [50_000, 200_000, 800_000, 3_200_000],
            "sppm": [2, 8, 32, 128]}


SWEEP_SCENES_QUICK = ("cornell-diffuse",)
SWEEP_SCENES_FULL = ("cornell-diffuse", "glass-under-area-light", "bench-path")


def convergence(ctx: Context) -> SectionResult:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    b = ctx.budget
    quick = b.name == "quick"
    names = ctx.selection.get("convergence") or (
        SWEEP_SCENES_QUICK if quick else SWEEP_SCENES_FULL)
    summary: dict = {"target_relmse": TARGET, "scenes": {}}
    html, verdicts, vrows = [], [], []
    for name in names:
        scene, ref, depth = scene_reference(ctx, name)
        floor = float(np.mean(ref.var / (ref.mean**2 + RELMSE_EPS)))
        fig, ax = plt.subplots(figsize=(4.2, 3.2))
        rows, per = [], {}
        for integ, budgets in sweeps(quick).items():
            t, e, se = [], [], []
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
                se.append(relmse_se(est.mean, ref.mean))
            t, e = np.asarray(t), np.asarray(e)
            slope = fit_slope(t, e)
            tt, how = time_to(t, e)
            per[integ] = {"budgets": budgets, "seconds": t.tolist(), "relmse": e.tolist(),
                          "slope": slope, "time_to_1pct": tt, "how": how}
            if integ == "path":
                v = _path_verdict(name, np.asarray(budgets, float), e, np.asarray(se),
                                  b.alpha)
            else:
                base = render_options(ctx, integ, {"max_depth": depth}, b.width, b.height)
                v, row = biased.biased_verdict(ctx, scene, name, integ, ref, base)
                v.section = "convergence"
                vrows.append(row)
            verdicts.append(v)
            per[integ]["verdict"] = v.to_dict()
            ax.loglog(t, e, "o-", label=f"{integ} (slope {slope:.2f})")
            rows.append(f"<tr><td>{esc(integ)}</td><td>{esc(budgets)}</td>"
                        f"<td>{esc(', '.join(f'{x:.3g}' for x in t))}</td>"
                        f"<td>{esc(', '.join(f'{x:.2e}' for x in e))}</td>"
                        f"<td>{fmt(slope)}</td><td>{_time_cell(tt, how)}</td>"
                        f"<td class='{esc(v.status)}'>{esc(v.status)}</td></tr>")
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
            f"<th>relMSE</th><th>slope (time)</th><th>time to 1 % relMSE</th>"
            f"<th>verdict</th></tr>" + "".join(rows) + "</table></div><p>Reference noise "
            f"subtracted from relMSE: {floor:.2e}.</p>")
    bias_html, bias = photon_bias(ctx)
    summary["photon_bias"] = bias
    summary["verdicts"] = [v.to_dict() for v in verdicts]
    body = ("<p>relMSE (eps = 1e-2) against time, log-log: the slope is -1 for an "
            "unbiased estimator (relMSE is a variance: 1/time; RMSE would fall as "
            "time^-1/2). Verdicts: the path tracer's relMSE against its spp has slope -1 "
            "(weighted least squares in log-log, weights from relMSE's standard error "
            f"over its pixels; z test of the slope at alpha = {b.alpha}; spp, not "
            "seconds: a render's fixed costs bend the time axis, and time is a "
            "benchmark, not a statistic); photon mapping and SPPM: their error falls "
            "with the budget to the reference (the consistency test of "
            "rtref.validation.biased, as in the matrix). Time to 1 % is the time from "
            "which the "
            "curve stays below it.</p>" + "".join(html)
            + "<h3>Consistency of photon mapping and SPPM</h3>" + biased.TABLE_HEAD
            + "".join(vrows) + "</table>" + bias_html)
    return SectionResult("convergence", "What accuracy costs in time", body, summary,
                         verdicts)


def _time_cell(tt: float, how: str) -> str:
    return esc(f"{tt:.3g} s ({how})" if math.isfinite(tt) else how)


def _path_verdict(name: str, spp: np.ndarray, e: np.ndarray, se: np.ndarray,
                  alpha: float) -> Verdict:
    """The path tracer's relMSE falls as 1/spp (:func:`slope_test` with relMSE's
    standard errors)."""
    st = slope_test(spp, e, -1.0, alpha, se)
    ci = st.get("ci", (float("nan"),) * 2)
    v = Verdict("convergence", name, "path", "pass" if st["pass"] else "fail",
                "relMSE falls as 1/spp (log-log slope -1)", st.get("p_value"), alpha,
                {**st, "spp": spp.tolist(), "relmse": e.tolist(),
                 "relmse_se": se.tolist()},
                f"slope {st['slope']:.3f}, {1 - alpha:.0%} interval "
                f"[{ci[0]:.3f}, {ci[1]:.3f}]")
    if "se" in st:  # the slope's error the test finds at 80 %
        crit = float(sps.norm.isf(alpha / 2) if math.isinf(st["dof"])
                     else sps.t.isf(alpha / 2, st["dof"]))
        state_power(v, {"slope": float(detectable_shift(crit, st["dof"])) * st["se"]})
    return v


def photon_bias(ctx: Context) -> tuple[str, dict]:
    """Photon mapping's relative bias on the mirror-image caustic against the photon
    count (radius fixed) and the radius (photons fixed)."""
    import matplotlib.pyplot as plt

    quick = ctx.budget.name == "quick"
    case = refs.CASES["mirror-image"]
    scene = loads_scene(case.xml)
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
