"""``rtref validate SCENE... [options] -o DIR``: compare integrators on the user's scenes.

The run plans its jobs (:mod:`rtref.study.plan`), renders those not yet under
``DIR/jobs/`` (each stored as it finishes, :class:`rtref.study.jobs.JobStore`), then
analyses them (:mod:`rtref.study.analysis`) and writes the report
(:mod:`rtref.study.report`): ``DIR/index.html``, ``DIR/img/``, ``DIR/summary.json`` and,
with ``--baseline``, ``DIR/changes.json`` (:mod:`rtref.study.changes`). The report's
files are written beside ``DIR``'s and moved in at the end, summary last.

``--cluster ray`` or ``ray://HOST:PORT`` renders the jobs on Ray actors
(:mod:`rtref.study.cluster`); each result is stored as it arrives, as in this process.

Ctrl-C stops after the job in progress is abandoned (its work-in-progress folder is
removed): every finished job stays, no new one starts, no report is written, and the
exit status is 130. Exit status otherwise: 0 when every verdict holds and (with
``--baseline``) no verdict changed; 3 otherwise; 2 on bad input.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from rtref.study.jobs import JobStore
from rtref.study.plan import Study

__all__ = ["main", "run_jobs", "study_from_args"]


def study_from_args(args) -> Study:
    """The checked :class:`Study` of ``rtref validate SCENE...``'s arguments (bad input
    raises :class:`rtref.SceneError`, the command's exit 2)."""
    from rtref.scene.errors import SceneError
    from rtref.study.plan import parse_budgets, parse_integrators, parse_reference

    if args.quick or args.full:
        raise SceneError("--quick/--full run the built-in suite; they take no scene files")
    if args.spp is not None and args.budgets is not None:
        raise SceneError("--spp and --budgets: give one of them (samples or wall times)")
    spp = parse_budgets(args.spp, "spp") if args.spp is not None else None
    budgets = parse_budgets(args.budgets, "budgets") if args.budgets is not None else None
    if spp is None and budgets is None:
        spp = [16]
    if args.seeds < 1:
        raise SceneError(f"--seeds {args.seeds}: expected a positive integer")
    for name in ("width", "height", "max_depth"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise SceneError(f"--{name.replace('_', '-')} {v}: expected a positive integer")
    paths = list(dict.fromkeys(args.paths or ()))
    for expr in paths:
        from rtref.lpe import compile_lpe

        try:
            compile_lpe(expr)
        except SceneError as e:  # it says where the expression is wrong
            raise SceneError(f"--paths: {e}") from None
    return Study([str(s) for s in args.scenes],
                 parse_integrators(args.integrators) if args.integrators else None,
                 spp, budgets, args.seeds, parse_reference(args.reference, args.reference_var),
                 args.width, args.height, args.max_depth, paths=paths,
                 allow_outside_paths=args.allow_outside_paths)


def run_jobs(jobs, store: JobStore, execute=None, log=None, progress=None,
             executor=None) -> int:
    """Render every job of ``jobs`` not yet in ``store``, storing each as it finishes;
    returns how many were rendered. A KeyboardInterrupt propagates after the job in
    progress is dropped. ``executor``: where the jobs run (:mod:`rtref.study.cluster`,
    entered by the caller); default this process."""
    from tqdm import tqdm

    from rtref.study.cluster import LocalExecutor

    if executor is None:
        executor = LocalExecutor()
    if execute is None:
        from rtref.study.execute import execute
    log = sys.stderr if log is None else log
    if progress is None:
        progress = log.isatty()
    store.sweep()
    todo = [j for j in jobs if not store.done(j)]
    print(f"rtref validate: {len(jobs)} jobs, {len(jobs) - len(todo)} finished before, "
          f"{len(todo)} to run", file=log, flush=True)
    bar = tqdm(total=len(todo), unit="job", file=log, disable=not progress or not todo,
               dynamic_ncols=True)
    try:
        for job, result in executor.map(todo, execute):
            store.put(job, result)
            bar.set_description(f"{Path(job.scene).stem} {job.integrator} {job.budget} "
                                f"s{job.seed}")
            bar.update(1)
    finally:
        bar.close()
    return len(todo)


def main(args, execute=None) -> int:
    """Entry point (module docstring); ``execute`` replaces the job runner (tests)."""
    from rtref.core.machine import machine_info
    from rtref.study.analysis import analyse
    from rtref.study.changes import changes, load_baseline
    from rtref.study.cluster import executor as make_executor
    from rtref.study.cluster import job_times
    from rtref.study.plan import plan as make_plan
    from rtref.study.report import scale_model, summary

    study = study_from_args(args)
    out = Path(args.output)
    baseline = load_baseline(args.baseline) if args.baseline is not None else None
    t0 = time.perf_counter()
    plan = make_plan(study)
    store = JobStore(out / "jobs")
    try:
        with make_executor(getattr(args, "cluster", "local")) as where:
            run_jobs(plan.jobs(), store, execute, executor=where)
    except KeyboardInterrupt:
        print(f"rtref validate: interrupted; {len(store.entries())} finished jobs kept in "
              f"{store.folder}; run the same command again to go on", file=sys.stderr)
        return 130
    analyses = analyse(plan, store)
    s = summary(plan, analyses, machine_info(), time.perf_counter() - t0,
                scale=scale_model(job_times(store, plan.jobs())))
    found = changes(baseline, s) if baseline is not None else None
    _write(out, s, analyses, found)
    c = s["counts"]
    print(f"rtref validate: {c['pass']} pass, {c['fail']} fail, {c['biased']} biased, "
          f"{c['skip']} skipped; report: {out / 'index.html'}", file=sys.stderr)
    for v in s["verdicts"]:
        if v["status"] == "fail":
            print(f"  FAIL {v['case']} / {v['integrator']}: {v['claim']} (p = "
                  f"{v['p_value']}) {v['note']}", file=sys.stderr)
    changed = False
    if found is not None:
        changed = any(e["kind"] == "verdict" for e in found)
        print(f"rtref validate: {len(found)} changes against {args.baseline} "
              f"({sum(e['kind'] == 'verdict' for e in found)} verdicts); "
              f"{out / 'changes.json'}", file=sys.stderr)
    return 0 if s["passed"] and not changed else 3


def _write(out: Path, s: dict, analyses, found) -> None:
    from rtref.study.report import dumps, write_html

    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".report.", dir=out))
    try:
        write_html(tmp, s, analyses)
        if found is not None:
            (tmp / "changes.json").write_text(json.dumps(found, indent=1))
        (tmp / "summary.json").write_text(dumps(s))
        if (out / "img").exists():
            shutil.rmtree(out / "img")
        os.replace(tmp / "img", out / "img")
        for name in ("index.html", "changes.json", "summary.json"):
            if (tmp / name).exists():
                os.replace(tmp / name, out / name)
            elif name == "changes.json" and (out / name).exists():
                (out / name).unlink()  # a stale one would describe another baseline
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
