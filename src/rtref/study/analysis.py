"""From finished jobs to a comparison's numbers: the reference, each run's errors, the
convergence fits and the verdicts.

Errors of a run against the reference's mean (:mod:`rtref.validation.metrics`):
``relmse`` (untrimmed), ``relmse_trimmed`` (the 0.1 % largest pixel terms dropped),
``mape`` and ``flip``, each with its standard error over pixels (``*_se``: the pixels'
terms' standard deviation over sqrt(pixels)), which is what a later report is compared
with (:mod:`rtref.study.changes`); ``efficiency`` is pbrt's 1 / (error x time) with
relMSE as the error.

Verdicts, one per (scene, integrator), at the largest budget:

- unbiased integrators: :func:`rtref.validation.stats.compare` of the render against the
  integrator's verdict reference (:mod:`rtref.study.plan`). The render's variance is
  its films' (pooled over seeds, :func:`pooled_film`); a Mitsuba render reports none,
  so there it is the spread of the seeds' renders, and the verdict needs ``--seeds 2``
  or more (else ``skip``, saying so). The
  verdict states its power (the image-wide error it finds at 80 %).
- photon mapping and SPPM: the multi-budget test (:func:`rtref.validation.biased.judge`).
- a job that failed on its own input: ``fail`` for an integrator the user named,
  ``skip`` with the error for one of the default list (it may not apply to the scene).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rtref.study.jobs import Job, JobResult, JobStore
from rtref.study.plan import BIASED, Plan, ScenePlan
from rtref.validation.context import Verdict
from rtref.validation.estimate import Estimate

__all__ = ["ERROR_TARGETS", "SceneAnalysis", "analyse"]

ERROR_TARGETS = (1e-2, 1e-3)  # the relMSE whose time to reach is reported
METRICS = ("relmse", "relmse_trimmed", "mape", "flip")


@dataclass
class SceneAnalysis:
    plan: ScenePlan
    reference: Estimate | None
    reference_info: dict
    runs: list[dict] = field(default_factory=list)
    images: dict = field(default_factory=dict)  # (integrator, budget, seed) -> mean
    verdicts: list[Verdict] = field(default_factory=list)
    convergence: dict = field(default_factory=dict)  # integrator -> fit
    errors: list[dict] = field(default_factory=list)  # failed jobs


def analyse(plan: Plan, store: JobStore) -> list[SceneAnalysis]:
    return [_scene(plan, sp, store) for sp in plan.scenes]


def _results(store: JobStore, jobs: list[Job]) -> list[JobResult]:
    out = [store.get(j) for j in jobs]
    missing = [j.key() for j, r in zip(jobs, out, strict=True) if r is None]
    if missing:
        raise RuntimeError(f"jobs not finished: {', '.join(missing[:3])}")
    return out


def _estimate_of(results: list[JobResult]) -> Estimate:
    return Estimate.from_renders([r.mean for r in results])


def pooled_film(results: list[JobResult]) -> Estimate:
    """The mean of equal-sized renders that each report the variance of their pixels'
    means: its variance is their mean variance over their count, its samples and degrees
    of freedom theirs summed (far more than the count of renders, which is all an
    estimate from the renders' spread would have)."""
    k = len(results)
    mean = np.mean([r.mean for r in results], axis=0)
    var = np.mean([np.asarray(r.variance, np.float64) for r in results], axis=0) / k
    dof = sum(float(r.dof if r.dof is not None else r.spp - 1) for r in results)
    return Estimate(mean, var, max(sum(r.spp for r in results), 2), dof=dof)


def _reference(plan: Plan, sp: ScenePlan, store: JobStore) -> tuple[Estimate | None, dict]:
    info = {"kind": sp.reference_kind, "why": sp.reference_why,
            "jobs": [j.key() for j in sp.reference]}
    spec = plan.study.reference
    if spec.kind == "exr":
        from pathlib import Path

        from rtref.validation.compare import load_estimate

        est, _ = load_estimate(Path(spec.path), Path(spec.var), None, "REF")
        info["description"] = f"{spec.path} with variance {spec.var}"
        return est, info
    results = _results(store, sp.reference)
    bad = [r.error for r in results if r.error]
    if bad:
        info["error"] = bad[0]
        return None, info
    info["seconds"] = sum(r.seconds + r.compile_seconds for r in results)
    info["spp"] = results[0].spp
    info["replicas"] = len(results) // max(len(sp.sphere_fractions), 1)
    if sp.sphere_fractions:
        from rtref.validation.caustic_refs import sphere_limit

        n = info["replicas"]
        renders = {"renders": [[r.mean for r in results[i * n:(i + 1) * n]]
                               for i in range(len(sp.sphere_fractions))],
                   "radii": [[f] for f in sp.sphere_fractions]}
        est, more = sphere_limit(renders, plan.study.alpha)
        info["limit"] = more["limit"]
        info["description"] = (f"Mitsuba path, point lights as spheres of "
                               f"{' and '.join(f'{f:g}' for f in sp.sphere_fractions)} times "
                               f"their clearance, {n} x {info['spp']} spp each; "
                               f"{more['limit']}")
        return est, info
    info["description"] = (f"{sp.reference[0].integrator}, {len(results)} x "
                           f"{info['spp']} spp")
    return _estimate_of(results), info


def run_errors(mean: np.ndarray, ref: np.ndarray) -> dict:
    """A run's errors against the reference and their standard errors (module
    docstring)."""
    from rtref.validation.metrics import pixel_errors, trimmed_mean

    terms = pixel_errors(mean, ref)
    out = {}
    for k, x in terms.items():
        out[k] = float(np.mean(x))
        out[f"{k}_se"] = float(np.std(x) / math.sqrt(x.size))
    out["relmse_trimmed"], out["relmse_trimmed_se"] = trimmed_mean(terms["relmse"])
    return out


def _scene(plan: Plan, sp: ScenePlan, store: JobStore) -> SceneAnalysis:
    study = plan.study
    ref, info = _reference(plan, sp, store)
    a = SceneAnalysis(sp, ref, info)
    if ref is None:
        a.verdicts.append(Verdict("study", sp.label, "reference", "fail",
                                  "the reference renders", None, None, {}, info["error"]))
        return a
    named = set(study.integrators or ())
    failed: set[str] = set()
    for job in sp.runs:
        r = store.get(job)
        if r is None:
            raise RuntimeError(f"job not finished: {job.key()}")
        if r.error:
            if job.integrator not in failed:
                a.errors.append({"job": job.key(), "integrator": job.integrator,
                                 "error": r.error})
                failed.add(job.integrator)
            continue
        rec = {"scene": sp.scene, **({"paths": sp.paths} if sp.paths else {}),
               "integrator": job.integrator, "seed": job.seed,
               "seconds": r.seconds, "compile_seconds": r.compile_seconds,
               "spp": job.spp,
               "budget": job.seconds, "rendered_spp": int(r.spp), "job": job.key()}
        if job.spp is None:
            del rec["spp"]
        else:
            del rec["budget"]
        rec.update(run_errors(r.mean, ref.mean))
        rec["efficiency"] = (1.0 / (rec["relmse"] * r.seconds)
                             if rec["relmse"] > 0 and r.seconds > 0 else None)
        a.runs.append(rec)
        a.images[(job.integrator, job.budget, job.seed)] = r.mean
    for integ in dict.fromkeys(j.integrator for j in sp.runs):
        if integ in failed:
            err = next(e["error"] for e in a.errors if e["integrator"] == integ)
            a.verdicts.append(Verdict(
                "study", sp.scene, integ, "fail" if integ in named else "skip",
                f"{integ} renders the scene", None, None, {}, err))
            continue
        a.convergence[integ] = _convergence([x for x in a.runs if x["integrator"] == integ])
        a.verdicts.append(_verdict(plan, sp, store, integ, ref, info))
    return a


def _convergence(runs: list[dict]) -> dict:
    """Per budget the mean over seeds of time and errors; the log-log slope of each error
    against time, and the time to reach each of :data:`ERROR_TARGETS` in relMSE."""
    from rtref.validation.sections.convergence import fit_slope, time_to

    by: dict = {}
    for r in runs:
        by.setdefault(r.get("spp", r.get("budget")), []).append(r)
    keys = sorted(by)
    t = np.array([np.mean([r["seconds"] for r in by[k]]) for k in keys])
    out = {"budgets": keys, "seconds": t.tolist()}
    for m in METRICS:
        e = np.array([np.mean([r[m] for r in by[k]]) for k in keys])
        out[m] = e.tolist()
        out[f"slope_{m}"] = fit_slope(t, e)
    out["time_to_relmse"] = {f"{x:g}": dict(zip(("seconds", "how"), time_to(t, np.array(
        out["relmse"]), x), strict=True)) for x in ERROR_TARGETS}
    return out


def _verdict(plan: Plan, sp: ScenePlan, store: JobStore, integ: str, ref: Estimate,
             info: dict) -> Verdict:
    from rtref.validation.stated_power import state_power
    from rtref.validation.stats import compare

    study = plan.study
    alpha = study.alpha
    if integ in BIASED and integ in sp.bias:
        return _biased_verdict(plan, sp, store, integ, ref)
    against, against_name = ref, f"the reference ({info['description']})"
    why_ref = ""
    if integ in sp.verdict_refs:
        jobs, why_ref = sp.verdict_refs[integ]
        results = _results(store, jobs)
        against = _estimate_of(results)
        against_name = f"{jobs[0].integrator}" + (
            " subset whitted" if dict(jobs[0].options).get("subset") else "") + (
            f", {len(results)} x {results[0].spp} spp")
    top = max(j.spp if j.spp is not None else j.seconds for j in sp.runs
              if j.integrator == integ)
    jobs = [j for j in sp.runs if j.integrator == integ
            and (j.spp if j.spp is not None else j.seconds) == top]
    results = _results(store, jobs)
    claim = f"{integ} = {against_name}"
    if all(r.variance is not None for r in results):
        test = pooled_film(results)
    elif len(results) >= 2:
        test = _estimate_of(results)
    else:
        return Verdict("study", sp.label, integ, "skip", claim, None, alpha, {},
                       "the renderer reports no variance of its pixels: a verdict needs "
                       "--seeds 2 or more")
    cmp = compare(test, against, alpha=alpha, metrics=False)
    v = Verdict("study", sp.label, integ, "pass" if cmp.verdict == "same" else "fail",
                claim, cmp.p_value, alpha,
                {"budget": jobs[0].budget, "seeds": len(results),
                 "family_p": cmp.family_p}, why_ref)
    state_power(v, cmp.power)
    return v


def _biased_verdict(plan: Plan, sp: ScenePlan, store: JobStore, integ: str,
                    ref: Estimate) -> Verdict:
    from rtref.validation.biased import judge

    budgets, per_seed = sp.bias[integ]
    if len(per_seed) < 2:
        return Verdict("study", sp.label, integ, "skip",
                       f"{integ}'s error falls as its bias model says", None,
                       plan.study.alpha, {"budgets": budgets},
                       "the multi-budget test needs --seeds 2 or more (its noise is "
                       "estimated over seeds)")
    stacks = []
    for level in range(len(budgets)):
        results = _results(store, [seed[level] for seed in per_seed])
        bad = [r.error for r in results if r.error]
        if bad:
            return Verdict("study", sp.label, integ, "fail", f"{integ} renders the scene",
                           None, None, {}, bad[0])
        stacks.append(np.stack([r.mean for r in results]).astype(np.float64))
    v, _ = judge(sp.label, integ, budgets, stacks, ref, plan.study.alpha)
    v.section = "study"
    return v
