"""``rtref validate [--quick] [-o DIR]``: run the validation suite, write the report.

The report is ``DIR/index.html`` (images, z maps, p-value histograms, convergence
plots, the pass/fail table, machine details and versions; PNGs under ``DIR/img/``) and
``DIR/summary.json`` (every verdict with its statistics, per-section summaries, the
machine, the run time). It is written into a temporary folder beside ``DIR`` and
renamed into place at the end, so a failed or interrupted run leaves no half report
(an existing ``DIR`` is replaced only by a complete new one).

Renders are jobs (:mod:`rtref.study.jobs`), as in ``rtref validate SCENE...``: every
render of a scene from a file or from XML text is stored under ``DIR/jobs/`` as it
finishes (:meth:`rtref.validation.context.Context.job`), so an interrupted run keeps
them, the next run renders only what is missing, and a run of the same renderer
version finds them all (the report's ``jobs`` count says how many it rendered).
Scenes changed in memory (calibration's scaled lights and colours) are rendered
directly.

Exit status: 0 when no verdict is ``fail``; 3 when some verdict is ``fail`` (as for
``rtref compare``'s "different"); 2 for bad arguments; an internal error propagates
(the CLI's status 1). ``biased`` (a photon mapper measurably off the reference: its
bias is reported) and ``skip`` do not fail the run; see
:mod:`rtref.validation.context`.

Sections are functions ``section(ctx) -> SectionResult``, one module each in
:mod:`rtref.validation.sections`, listed in :data:`SECTIONS`; adding one is one module and
one line there.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from rtref.core.machine import machine_info
from rtref.validation.context import (
    FULL,
    QUICK,
    Budget,
    Context,
    SectionResult,
    esc,
    fmt,
    json_default,
)
from rtref.validation.stated_power import power_cell

__all__ = ["SECTIONS", "main", "run"]


def _lazy(target: str):
    """The section ``module:function``, imported when it runs (so that importing the
    report does not import Mitsuba and every suite)."""
    def section(ctx):
        module, name = target.split(":")
        return getattr(importlib.import_module(module), name)(ctx)

    section.__name__ = target
    return section


# (key, function): the report's sections, in order.
SECTIONS = [
    ("closed_forms", _lazy("rtref.validation.sections.closed_forms:closed_forms")),
    ("energy", _lazy("rtref.validation.sections.energy:energy")),
    ("matrix", _lazy("rtref.validation.sections.matrix:cross_renderer")),
    ("imported", _lazy("rtref.validation.sections.imported:imported")),
    ("convergence", _lazy("rtref.validation.sections.convergence:convergence")),
    ("calibration", _lazy("rtref.validation.sections.calibration:calibration")),
    ("light_paths", _lazy("rtref.validation.sections.light_paths:light_paths")),
    ("robustness", _lazy("rtref.validation.sections.robustness:robustness")),
]


def run(output, budget: Budget = QUICK, sections: list[str] | None = None,
        selection: dict | None = None, log=None, cluster: str = "local") -> dict:
    """Run the suite and write the report to ``output`` (atomically); returns the
    summary. ``sections``: keys of :data:`SECTIONS` to run (default all);
    ``selection``: narrower case lists per section (tests use it); ``cluster``: where
    the renders that are jobs run (:func:`rtref.study.cluster.executor`; the sections
    ask for one render at a time, so a cluster runs them where it has room, one by
    one)."""
    from rtref.study.cluster import executor
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{output.name}.", dir=output.parent))
    tmp.chmod(0o755)  # mkdtemp's 0700 would hide the report from other users
    try:
        with executor(cluster) as ex:
            summary = _run_into(tmp, budget, sections, selection, log, output / "jobs",
                                None if cluster == "local" else ex)
        _replace(tmp, output)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return summary


def _run_into(out: Path, budget: Budget, keys, selection, log, jobs: Path,
              ex=None) -> dict:
    ctx = Context(budget, out, log, selection, jobs, ex)
    machine = machine_info()  # the commit at the start: the checkout may move during a run
    t0 = time.perf_counter()
    results: list[SectionResult] = []
    seconds: dict[str, float] = {}
    for key, fn in SECTIONS:
        if keys is not None and key not in keys:
            continue
        ctx.log(f"section {key}")
        s0 = time.perf_counter()
        results.append(fn(ctx))
        seconds[key] = time.perf_counter() - s0
    verdicts = [v for r in results for v in r.verdicts]
    counts = {s: sum(v.status == s for v in verdicts) for s in ("pass", "fail", "biased",
                                                                 "skip")}
    summary = {
        "suite": budget.name, "budget": budget.__dict__, "machine": machine,
        "seconds": {"total": time.perf_counter() - t0, **seconds},
        "counts": counts, "passed": counts["fail"] == 0,
        "jobs": {"rendered": ctx.jobs_run, "cluster": "local" if ex is None else ex.name,
                 "stored": len(ctx.store.entries()) if ctx.store is not None else 0},
        "verdicts": [v.to_dict() for v in verdicts],
        "sections": {r.key: r.summary for r in results},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=json_default))
    (out / "index.html").write_text(_page(summary, results))
    return summary


def _replace(tmp: Path, output: Path) -> None:
    """Move the finished report into place, its job store kept; an old report is
    removed only after."""
    old = None
    if output.exists():
        old = output.with_name(f".{output.name}.old.{os.getpid()}")
        os.replace(output, old)
    os.replace(tmp, output)
    if old is not None:
        if (old / "jobs").is_dir() and not (output / "jobs").exists():
            os.replace(old / "jobs", output / "jobs")
        shutil.rmtree(old, ignore_errors=True)


CSS = """
body{font-family:sans-serif;font-size:13px;margin:1.5em;max-width:1400px}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 5px;
vertical-align:middle}th{background:#eee}.pass{background:#cfc}.fail{background:#f99;
font-weight:bold}.biased{background:#fe9}.skip{background:#ddd}img.px{image-rendering:
pixelated}figure{display:inline-block;margin:1px;text-align:center}figcaption{font-size:
10px}.row{display:flex;gap:1em;align-items:flex-start}code{font-size:12px}
"""


def _page(summary: dict, results: list[SectionResult]) -> str:
    m = summary["machine"]
    c = summary["counts"]
    overall = "PASS" if summary["passed"] else "FAIL"
    machine = "".join(f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>" for k, v in m.items())
    secs = "".join(f"<tr><td>{esc(k)}</td><td>{v:.1f}</td></tr>"
                   for k, v in summary["seconds"].items())
    table = "".join(
        f"<tr><td>{esc(v['section'])}</td><td>{esc(v['case'])}</td>"
        f"<td>{esc(v['integrator'])}</td><td class='{esc(v['status'])}'>"
        f"{esc(v['status'])}</td><td>{esc(v['claim'])}</td><td>{fmt(v['p_value'])}</td>"
        f"<td>{power_cell(v['measured'])}</td>"
        f"<td>{fmt(v['measured'].get('relative_bias'))}</td><td>{esc(v['note'])}</td></tr>"
        for v in summary["verdicts"])
    toc = "".join(f"<li><a href='#{esc(r.key)}'>{esc(r.title)}</a></li>" for r in results)
    body = "".join(f"<h2 id='{esc(r.key)}'>{esc(r.title)}</h2>{r.html}" for r in results)
    b = summary["budget"]
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>rtref validation "
        f"report</title><style>{CSS}</style></head><body><h1>rtref validation report "
        f"({esc(summary['suite'])} suite): <span class='{overall.lower()}'>{overall}"
        f"</span></h1><p>{c['pass']} pass, {c['fail']} fail, {c['biased']} biased "
        f"(measured and stated, not failures), {c['skip']} skipped. Every verdict is a "
        f"statistical test at false-positive rate alpha = {b['alpha']} (per verdict) "
        "unless it says otherwise. <b>Detects at 80 %</b>: the smallest error the verdict "
        "finds with probability at least 80 % (<i>image</i>: an image-wide relative error; "
        "otherwise the quantity it tests; a deterministic check finds every error past "
        "its tolerance). Status <b>biased</b>: photon mapping or SPPM differ "
        "from the reference by more than noise; the bias is given. Images are tone-"
        "mapped (sRGB, clipped); z maps: red where rtref is brighter, blue darker, full "
        f"at |z| = 5.</p><ul>{toc}<li><a href='#table'>All verdicts</a></li>"
        "<li><a href='#machine'>Machine and versions</a></li></ul>"
        f"{body}<h2 id='table'>All verdicts</h2><table><tr><th>section</th><th>case</th>"
        "<th>integrator</th><th>verdict</th><th>claim</th><th>p</th>"
        "<th>detects at 80 %</th><th>bias (rel.)</th>"
        f"<th>note</th></tr>{table}</table><h2 id='machine'>Machine and versions</h2>"
        f"<table>{machine}</table><h3>Run time [s]</h3><table>{secs}</table>"
        "</body></html>")


def main(args) -> int:
    """Entry point of ``rtref validate``: ``args.quick`` (bool) and ``args.output``
    (folder; default ``validation-report``). Returns the exit status (module
    docstring)."""
    quick = bool(getattr(args, "quick", False))
    output = getattr(args, "output", None) or "validation-report"
    budget = QUICK if quick else FULL
    summary = run(output, budget, cluster=getattr(args, "cluster", "local") or "local")
    c = summary["counts"]
    print(f"rtref validate ({budget.name}): {c['pass']} pass, {c['fail']} fail, "
          f"{c['biased']} biased, {c['skip']} skipped in "
          f"{summary['seconds']['total']:.0f} s; report: {Path(output) / 'index.html'}")
    for v in summary["verdicts"]:
        if v["status"] == "fail":
            print(f"  FAIL {v['section']} {v['case']} / {v['integrator']}: {v['claim']} "
                  f"(p = {v['p_value']})", file=sys.stderr)
    return 0 if summary["passed"] else 3
