"""A comparison's report: ``summary.json`` (its schema below) and ``index.html`` with the
images side by side at equal samples and at equal time, error maps, the error-against-time
plots (log-log, with fitted slopes) and the verdicts.

``summary.json`` (``"schema": "rtref-study/1"``; a new field keeps the version, a changed
or removed one raises it):

- ``kind``: ``"study"``; ``arguments``: the command's scenes, integrators, budgets,
  seeds and reference as given; ``machine``: the machine and versions
  (:func:`rtref.core.machine.machine_info`); ``seconds``: the run's wall time;
- ``reference``: ``{"spec": the --reference as given or "auto", "scenes": {scene:
  {"kind", "why", "description", "spp", "replicas", "seconds", "jobs"}}}`` (scenes keyed
  as in ``convergence``);
- ``runs``: one record per test render: ``scene`` (the path as given), ``paths`` (the
  light path expression of a per-class comparison, ``--paths``; absent for the whole
  image), ``integrator``
  (as given), ``spp`` (an integer) or ``budget`` (seconds), ``seed``, ``seconds``
  (execution wall time, kernel compilation excluded), ``compile_seconds``,
  ``rendered_spp``, ``relmse``, ``relmse_trimmed``, ``mape``, ``flip`` and each one's
  standard error ``*_se``, ``efficiency`` (1 / (relMSE x seconds)) and ``job`` (its entry
  under ``jobs/``);
- ``convergence``: per scene (``"SCENE [paths EXPR]"`` for a class) and integrator, per
  budget the seeds' mean time and errors, each error's log-log slope against time and
  the time to reach relMSE 1e-2 and 1e-3;
- ``verdicts``: as the suite's (``section`` ``"study"``, ``case`` the scene);
  ``counts``; ``passed``; ``failed_jobs``: the jobs that failed on their input, once each;
- ``scale`` (:func:`scale_model`): the jobs' measured durations, the measured per-job
  overhead of each executor that ran them, and the modelled wall time on 1 to 64 workers.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from rtref.study.analysis import METRICS, SceneAnalysis
from rtref.validation.context import esc, fmt, json_default
from rtref.validation.stated_power import power_cell

__all__ = ["SCHEMA", "scale_model", "summary", "write_html"]

SCHEMA = "rtref-study/1"


def summary(plan, analyses: list[SceneAnalysis], machine: dict, seconds: float,
            scale: dict | None = None) -> dict:
    s = plan.study
    verdicts = [v for a in analyses for v in a.verdicts]
    counts = {k: sum(v.status == k for v in verdicts) for k in ("pass", "fail", "biased",
                                                                "skip")}
    ref = s.reference
    return {
        "schema": SCHEMA, "kind": "study",
        "arguments": {"scenes": s.scenes, "integrators": s.integrators, "spp": s.spp,
                      "paths": s.paths,
                      "budgets": s.budgets, "seeds": s.seeds,
                      "reference": _spec_text(ref), "width": s.width, "height": s.height,
                      "max_depth": s.max_depth, "alpha": s.alpha},
        "machine": machine, "seconds": seconds,
        "reference": {"spec": _spec_text(ref),
                      "scenes": {a.plan.label: a.reference_info for a in analyses}},
        "runs": [r for a in analyses for r in a.runs],
        "convergence": {a.plan.label: a.convergence for a in analyses},
        "verdicts": [v.to_dict() for v in verdicts],
        "counts": counts, "passed": counts["fail"] == 0,
        "failed_jobs": [e for a in analyses for e in a.errors],
        "warnings": {a.plan.label: a.plan.warnings for a in analyses if a.plan.warnings},
        **({"scale": scale} if scale is not None else {}),
    }


# ---- Scale model ----
WORKERS = (1, 2, 4, 8, 16, 32, 64)


def scale_model(times: list[dict], workers=WORKERS) -> dict:
    """The run's wall time on ``workers`` workers, modelled from its jobs' measured
    times (``times``: :func:`rtref.study.cluster.job_times`, in the order the jobs are
    sent).

    A job's duration is its execution time plus the executor's per-job overhead: the
    median over the jobs it ran of the driver's round trip less the render's execution
    and compilation (scene loading, the device scene's build, transfers, storing); the
    Ray executor's where it ran any, else this process's. The jobs are list-scheduled as
    the executor sends them: in order, each to the worker that is free first. Every
    worker first compiles the kernels once, at most the run's whole compile time (an
    upper bound: a worker compiles only the kernels of the jobs it gets), so the model
    gives ``compile + makespan`` and the bound ``max(sum / W, longest)`` without
    compilation.
    """
    import heapq

    overhead: dict = {}
    for name in sorted({t["executor"] for t in times if t.get("executor")}):
        extra = [t["job_wall_seconds"] - t["seconds"] - t["compile_seconds"] for t in times
                 if t.get("executor") == name and t.get("job_wall_seconds") is not None]
        if extra:
            run = [t["seconds"] for t in times if t.get("executor") == name]
            overhead[name] = {"seconds": float(np.median(extra)), "jobs": len(extra),
                              "of_median_job": float(np.median(extra) / max(np.median(run),
                                                                            1e-9))}
    used = overhead.get("ray", overhead.get("local", {"seconds": 0.0}))["seconds"]
    d = [t["seconds"] + used for t in times]
    compile_s = float(sum(t["compile_seconds"] for t in times))
    rows = []
    for w in workers:
        free = [0.0] * w
        for x in d:
            heapq.heapreplace(free, free[0] + x)
        makespan = max(free) if d else 0.0
        rows.append({"workers": w, "wall_seconds": compile_s + makespan,
                     "bound_seconds": max(sum(d) / w, max(d, default=0.0)),
                     "speedup": (compile_s + sum(d)) / max(compile_s + makespan, 1e-9)})
    return {"jobs": len(times), "job_seconds": [t["seconds"] for t in times],
            "overhead": overhead, "overhead_used_seconds": used,
            "compile_seconds": compile_s, "serial_seconds": compile_s + sum(d),
            "model": rows}


def _scale_html(scale: dict) -> str:
    if not scale.get("jobs"):
        return ""
    o = "; ".join(f"{esc(k)} {fmt(v['seconds'])} s per job ({100 * v['of_median_job']:.1f} "
                  f"% of the median job, {v['jobs']} jobs)" for k, v in scale["overhead"].items())
    rows = "".join(f"<tr><td>{r['workers']}</td><td>{fmt(r['wall_seconds'])}</td>"
                   f"<td>{fmt(r['bound_seconds'])}</td><td>{r['speedup']:.2f}</td></tr>"
                   for r in scale["model"])
    return (f"<h2>Scale model</h2><p>{scale['jobs']} jobs, {fmt(scale['serial_seconds'])} s "
            f"in one worker (compilation {fmt(scale['compile_seconds'])} s). Measured "
            f"overhead: {o or 'not measured in this run'}. Modelled wall time: the jobs "
            "list-scheduled in order on W workers, each compiling the kernels once "
            "(src/rtref/study/report.py, scale_model).</p><table><tr><th>workers</th>"
            "<th>wall, s</th><th>bound without compilation, s</th><th>speed-up</th></tr>"
            + rows + "</table>")


def _spec_text(ref) -> str:
    if ref.kind == "auto":
        return "auto"
    if ref.kind == "exr":
        return ref.path
    return f"{ref.integrator if ref.kind == 'mitsuba' else 'rtref:' + ref.integrator}" \
           f"@{ref.spp}"


def dumps(summary_: dict) -> str:
    return json.dumps(summary_, indent=1, default=json_default)


# ---- HTML ----
CSS = """body{font-family:sans-serif;font-size:13px;margin:1.5em;max-width:1400px}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 5px}
th{background:#eee}.pass{background:#cfc}.fail{background:#f99;font-weight:bold}
.biased{background:#fe9}.skip{background:#ddd}figure{display:inline-block;margin:2px;
text-align:center}figcaption{font-size:10px}img{image-rendering:pixelated}"""


class Images:
    """PNGs under ``out/img/``, named uniquely."""

    def __init__(self, out: Path) -> None:
        self.out = out
        (out / "img").mkdir(parents=True, exist_ok=True)
        self.n = 0

    def save(self, rgb8: np.ndarray) -> str:
        from PIL import Image

        self.n += 1
        rel = f"img/{self.n:04d}.png"
        Image.fromarray(np.ascontiguousarray(rgb8)).save(self.out / rel, optimize=True)
        return rel

    def render(self, image: np.ndarray) -> str:
        from rtref.io.images import to_srgb8

        return self.save(to_srgb8(image, 0.0))

    def error(self, terms: np.ndarray) -> str:
        """relMSE's pixel terms on a log scale, 1e-4 (black) to 1 (white) (magma)."""
        import matplotlib

        x = np.clip((np.log10(np.maximum(terms, 1e-12)) + 4.0) / 4.0, 0.0, 1.0)
        rgb = matplotlib.colormaps["magma"](x)[..., :3]
        return self.save((rgb * 255 + 0.5).astype(np.uint8))

    def figure(self, fig) -> str:
        import matplotlib.pyplot as plt

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=80, bbox_inches="tight")
        plt.close(fig)
        self.n += 1
        rel = f"img/{self.n:04d}.png"
        (self.out / rel).write_bytes(buf.getvalue())
        return rel


def _fig(src: str, caption: str, width: int) -> str:
    return (f"<figure><img src='{esc(src)}' width='{width}'><figcaption>{esc(caption)}"
            "</figcaption></figure>")


def write_html(out: Path, summary_: dict, analyses: list[SceneAnalysis]) -> None:
    imgs = Images(out)
    c = summary_["counts"]
    parts = [f"<!doctype html><meta charset='utf-8'><title>rtref comparison</title>"
             f"<style>{CSS}</style><h1>Integrator comparison: "
             f"{'PASS' if summary_['passed'] else 'FAIL'}</h1><p>{c['pass']} pass, "
             f"{c['fail']} fail, {c['biased']} biased, {c['skip']} skipped; "
             f"{summary_['seconds']:.1f} s. Machine: {esc(summary_['machine'].get('cpu'))}, "
             f"rtref {esc(summary_['machine'].get('rtref'))} "
             f"{esc(summary_['machine'].get('git_commit', ''))[:12]}, Mitsuba "
             f"{esc(summary_['machine'].get('mitsuba'))}.</p>"]
    for a in analyses:
        parts.append(_scene_html(a, imgs))
    parts.append(_scale_html(summary_.get("scale", {})))
    (out / "index.html").write_text("".join(parts))


def _scene_html(a: SceneAnalysis, imgs: Images) -> str:
    sp, info = a.plan, a.reference_info
    h = [f"<h2>{esc(sp.label)}</h2><p>Reference: {esc(info.get('description', ''))}. "
         f"Why: {esc(info['why'])}.</p>"]
    if sp.warnings:
        h.append("<p>Conversion for Mitsuba: " + esc("; ".join(sp.warnings)) + "</p>")
    if a.reference is None:
        return "".join(h) + f"<p class='fail'>The reference failed: {esc(info['error'])}</p>"
    w = max(128, min(256, 4 * sp.options["width"]))
    integs = list(a.convergence)
    if a.runs:
        budgets = sorted({r.get("spp", r.get("budget")) for r in a.runs})
        unit = "spp" if "spp" in a.runs[0] else "s"
        h.append("<h3>Equal " + ("samples" if unit == "spp" else "time") + "</h3>")
        for b in budgets:
            row = [_fig(imgs.render(a.reference.mean), "reference", w)]
            for i in integs:
                key = (i, f"{b}spp" if unit == "spp" else f"{b:g}s", 0)
                if key in a.images:
                    row.append(_fig(imgs.render(a.images[key]), f"{i} {b:g} {unit}", w))
            h.append("<div>" + "".join(row) + "</div>")
        h.append(_equal_time(a, imgs, w, unit))
        h.append(_plots(a, imgs))
    h.append(_verdict_table(a))
    h.append(_runs_table(a))
    if a.errors:
        h.append("<h3>Jobs that failed on their input</h3><ul>" + "".join(
            f"<li>{esc(e['integrator'])}: {esc(e['error'])}</li>" for e in a.errors)
            + "</ul>")
    return "".join(h)


def _equal_time(a: SceneAnalysis, imgs: Images, w: int, unit: str) -> str:
    """With spp budgets: per integrator the seed-0 run whose time is nearest (in log) the
    median of the integrators' largest-budget times, and its error map."""
    from rtref.validation.metrics import pixel_errors

    tops = [max(r["seconds"] for r in a.runs if r["integrator"] == i) for i in a.convergence]
    if not tops:
        return ""
    target = float(np.median(tops))
    row, maps = [], []
    for i in a.convergence:
        runs = [r for r in a.runs if r["integrator"] == i and r["seed"] == 0]
        if not runs:
            continue
        r = min(runs, key=lambda r: abs(np.log(max(r["seconds"], 1e-9) / target)))
        b = r.get("spp", r.get("budget"))
        img = a.images[(i, f"{b}spp" if unit == "spp" else f"{b:g}s", 0)]
        label = f"{i} {b:g} {unit}, {r['seconds']:.2g} s"
        row.append(_fig(imgs.render(img), label, w))
        maps.append(_fig(imgs.error(pixel_errors(img, a.reference.mean)["relmse"]),
                         f"relMSE {r['relmse']:.2g}", w))
    return (f"<h3>Equal time (about {target:.2g} s) and error maps (relMSE per pixel, "
            "log scale 1e-4 to 1)</h3><div>" + "".join(row) + "</div><div>"
            + "".join(maps) + "</div>")


def _plots(a: SceneAnalysis, imgs: Images) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(METRICS), figsize=(4 * len(METRICS), 3.2))
    for ax, m in zip(axes, METRICS, strict=True):
        for i, cv in a.convergence.items():
            t, e = np.array(cv["seconds"]), np.array(cv[m])
            ok = (t > 0) & (e > 0)
            if ok.any():
                ax.loglog(t[ok], e[ok], "o-", label=f"{i} ({cv[f'slope_{m}']:.2f})")
        ax.set_xlabel("seconds (compilation excluded)")
        ax.set_title(m)
        ax.legend(fontsize=7, title="slope", title_fontsize=7)
    return "<h3>Error against time</h3>" + _fig(imgs.figure(fig), "log-log; the legend "
                                                "gives each fitted slope", 1100)


def _verdict_table(a: SceneAnalysis) -> str:
    rows = "".join(
        f"<tr><td>{esc(v.integrator)}</td><td class='{esc(v.status)}'>{esc(v.status)}</td>"
        f"<td>{esc(v.claim)}</td><td>{fmt(v.p_value)}</td><td>{power_cell(v.measured)}</td>"
        f"<td>{esc(v.note)}</td></tr>" for v in a.verdicts)
    return ("<h3>Verdicts</h3><table><tr><th>integrator</th><th>status</th><th>claim</th>"
            "<th>p</th><th>detects at 80 %</th><th>note</th></tr>" + rows + "</table>")


def _runs_table(a: SceneAnalysis) -> str:
    cols = ["integrator", "spp", "budget", "seed", "seconds", "compile_seconds",
            "relmse", "relmse_trimmed", "mape", "flip", "efficiency"]
    cols = [c for c in cols if any(c in r for r in a.runs)]
    rows = "".join("<tr>" + "".join(f"<td>{fmt(r.get(c)) if c != 'integrator' else esc(r[c])}"
                                    "</td>" for c in cols) + "</tr>" for r in a.runs)
    conv = "".join(
        f"<tr><td>{esc(i)}</td>" + "".join(f"<td>{fmt(cv[f'slope_{m}'])}</td>" for m in METRICS)
        + "".join(f"<td>{fmt(x['seconds'])} ({esc(x['how'])})</td>"
                  for x in cv["time_to_relmse"].values()) + "</tr>"
        for i, cv in a.convergence.items())
    targets = next(iter(a.convergence.values()))["time_to_relmse"] if a.convergence else {}
    return ("<h3>Runs</h3><table><tr>" + "".join(f"<th>{esc(c)}</th>" for c in cols)
            + "</tr>" + rows + "</table><h3>Slopes against time, and time to reach "
            "relMSE</h3><table><tr><th>integrator</th>"
            + "".join(f"<th>slope {m}</th>" for m in METRICS)
            + "".join(f"<th>to relMSE {esc(k)} [s]</th>" for k in targets) + "</tr>"
            + conv + "</table>")
