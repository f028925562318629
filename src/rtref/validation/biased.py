"""Verdicts for the consistent but biased estimators, photon mapping and SPPM: the
renders at several budgets that the suite's sections make and judge with the multi-budget test
of :mod:`rtref.validation.bias_model` (where the test, its bias models and its power are
described), and the report's rows of it.
"""

from __future__ import annotations

import math
import time

import numpy as np

from rtref.validation.bias_model import FACTOR, MODELS, BiasTest, bias_test, power_check
from rtref.validation.context import Context, Verdict, esc, fmt
from rtref.validation.stats import Estimate

__all__ = ["biased_renders", "biased_verdict", "budget_options", "case_inputs",
           "injected_gain", "judge",
           "levels_of", "verdict_and_estimate"]


def budget_key(integrator: str) -> str:
    return {"photon": "photons", "sppm": "spp"}[integrator]


def biased_renders(ctx: Context, scene, name: str, options: dict, seeds: int,
                   seed0: int) -> np.ndarray:
    """``seeds`` renders with seeds ``seed0 + 1000 s`` (as :meth:`Context.rtref_estimate`
    does), stacked ``(seeds, H, W, 3)``; cached in ``ctx.cache``."""
    key = ("biased-renders", name, tuple(sorted(options.items())), seeds, seed0)
    if key not in ctx.cache:
        out = []
        for s in range(seeds):
            est, _ = ctx.rtref(scene, **{**options, "seed": seed0 + 1000 * s})
            out.append(est.mean)
        ctx.cache[key] = np.stack(out)
    return ctx.cache[key]


def budget_options(integrator: str, base: dict, n: int, radius: float) -> dict:
    """The render options at budget ``n`` of a verdict whose report budget is ``base``'s.

    Photon mapping's maximum search distance ``radius`` (``base``'s, or the scene's)
    shrinks as ``n^-1/2`` from the report's budget on: a fixed cap's disc keeps its blur
    at every photon count, so the estimator with a fixed ``radius`` is not consistent
    where fewer than k photons lie within it, while the sequence the verdict renders,
    whose cap shrinks as the k-nearest disc does, is; at the report's budget the render
    is the one the user asked for."""
    key = budget_key(integrator)
    n0 = int(base[key])
    out = {**base, key: n}
    if integrator == "photon" and n != n0:
        out["radius"] = radius * math.sqrt(n0 / n)
    return out


def levels_of(integrator: str) -> int:
    """Budgets the verdict renders: one more than the bias model has terms."""
    return len(MODELS[integrator]) + 1


def biased_verdict(ctx: Context, scene, name: str, integrator: str, ref: Estimate,
                   base_options: dict, levels: int | None = None,
                   groups: dict | None = None) -> tuple[Verdict, str]:
    """The verdict of ``integrator`` (photon or sppm) on ``scene`` against ``ref``.

    ``base_options`` are the report's render options (its budget); the renders at
    ``FACTOR``, ``FACTOR^2``, ... times it (``levels`` budgets in all, by default
    :func:`levels_of`) are made here,
    ``ctx.budget.biased_replicas`` seeds each, and cached. Status: ``fail`` if (a) or
    (b) rejects; else ``pass`` if the report's render agrees with the reference
    (:func:`rtref.validation.stats.compare`), else ``biased``. ``groups``: weighted
    pixel groups tested beside the tiles (:func:`bias_test`; a caustic's pixels).
    """
    from rtref.rendering.options import resolve_options

    key = budget_key(integrator)
    n0 = int(base_options[key])
    budgets = [n0 * FACTOR**j for j in range(levels or levels_of(integrator))]
    R = ctx.budget.biased_replicas
    seed = int(base_options.get("seed", 1))
    radius = base_options.get("radius") or resolve_options(scene).radius
    ctx.cache[("biased-radius", name)] = radius
    stacks = []
    for n in budgets:
        ctx.log(f"biased {name} / {integrator} {key}={n} ({R} seeds)")
        # The same seeds at every budget, as rtref_estimate's (the renders pair up).
        stacks.append(biased_renders(ctx, scene, name,
                                     budget_options(integrator, base_options, n, radius),
                                     R, seed))
    return judge(name, integrator, budgets, stacks, ref, ctx.budget.alpha, groups)


def verdict_and_estimate(ctx: Context, scene, name: str, integ: str, ref: Estimate,
                         opts: dict, groups: dict | None = None):
    """``(estimate, timing, (verdict, html))`` for photon mapping or SPPM: the
    multi-budget verdict (:func:`biased_verdict`) and, from its renders at the report's
    budget (cached, not rendered twice), the estimate a section compares and shows."""
    t0 = time.perf_counter()
    judged = biased_verdict(ctx, scene, name, integ, ref, opts, groups=groups)
    stack = biased_renders(ctx, scene, name, opts, ctx.budget.biased_replicas,
                           int(opts.get("seed", 1)))
    wall = time.perf_counter() - t0
    return Estimate.from_renders(list(stack)), {"wall": wall, "execute": wall,
                                                "compile": 0.0}, judged


def injected_gain(ctx: Context, name: str, integ: str, ref: Estimate, opts: dict,
                  gain: np.ndarray, groups: dict | None = None) -> dict:
    """The verdict again with ``gain`` (an ``(H, W, 3)`` image, e.g. 5 % of the caustic)
    added to every render at every budget: an error that does not fall with the budget,
    which the verdict must turn into ``fail``. Reads the renders
    :func:`biased_verdict` cached (nothing is rendered)."""
    key = budget_key(integ)
    n0, R, seed = int(opts[key]), ctx.budget.biased_replicas, int(opts.get("seed", 1))
    budgets = [n0 * FACTOR**j for j in range(levels_of(integ))]
    radius = ctx.cache[("biased-radius", name)]
    stacks = [ctx.cache[("biased-renders", name, tuple(sorted(
        budget_options(integ, opts, n, radius).items())), R, seed)] + gain for n in budgets]
    v, _ = judge(name, integ, budgets, stacks, ref, ctx.budget.alpha, groups)
    return {"status": v.status, "p": v.p_value, "why": v.note}


def judge(name: str, integrator: str, budgets, stacks: list[np.ndarray], ref: Estimate,
          alpha: float, groups: dict | None = None) -> tuple[Verdict, str]:
    """The verdict from paired renders ``stacks`` at ``budgets`` (see
    :func:`biased_verdict`)."""
    from rtref.validation.stats import compare

    key = budget_key(integrator)
    R = len(stacks[0])
    model = MODELS[integrator]
    bt = bias_test(stacks, budgets, model, ref, alpha, groups=groups)
    cmp = compare(Estimate.from_renders(stacks[0]), ref, alpha=alpha, metrics=False)
    if not bt.consistent:
        status, why = "fail", "the extrapolated limit differs from the reference"
    elif not bt.within_bound:
        status, why = "fail", "the bias exceeds what the budgets' difference predicts"
    else:
        status = "pass" if cmp.verdict == "same" else "biased"
        why = ""
    inj = {w: power_check(bt, bt.power[w], w) for w in ("tile", "image", *(groups or {}))}
    measured = {
        "budgets": budgets, "budget_key": key, "seeds": R, "beta": list(model),
        "p_consistency": bt.p_consistency, "p_bound": bt.p_bound,
        "p_same_as_reference": cmp.p_value,
        "bias_at_budget": bt.measured_bias,
        "bias_bound": {**bt.bound, "source": (
            f"model bias ~ {_terms(model)}, fitted per tile to the renders at "
            f"{len(budgets)} budgets, plus its one-sided critical value")},
        "power_80": bt.power, "power_80_check_by_injection": inj,
        "kappa": {f.size: f.kappa for f in bt.families},
        "kappa_own": {f.size: f.kappa_own for f in bt.families},
    }
    v = Verdict("biased", name, integrator, status,
                f"{integrator}'s error falls as {_terms(model)} to the reference",
                min(bt.p_consistency, bt.p_bound), alpha, measured, why)
    return v, _html(v, bt)


def _terms(model) -> str:
    return " + ".join(f"c{i + 1} n^-{b:.3g}" for i, b in enumerate(model))


def _html(v: Verdict, bt: BiasTest) -> str:
    m = v.measured
    b, pw = m["bias_at_budget"], m["power_80"]
    return (f"<tr><td>{esc(v.case)}</td><td>{esc(v.integrator)}</td>"
            f"<td class='{esc(v.status)}'>{esc(v.status)}</td>"
            f"<td>{esc(m['budgets'])}</td><td>{fmt(bt.p_consistency)}</td>"
            f"<td>{fmt(bt.p_bound)}</td><td>{b['image']:+.2%} / {b['tile_max_abs']:.2%}</td>"
            f"<td>{m['bias_bound']['image']:.2%} / {m['bias_bound']['tile_max']:.2%}</td>"
            f"<td>{pw['image']:.2%} / {pw['tile']:.2%}"
            + "".join(f" / {pw[g]:.2%}" for g in ("region", "caustic") if g in pw)
            + "</td>"
            f"<td>{esc(v.note)}</td></tr>")


TABLE_HEAD = ("<table><tr><th>case</th><th>integrator</th><th>verdict</th><th>budgets</th>"
              "<th>p (a) limit = reference</th><th>p (b) within bound</th>"
              "<th>bias at budget: image / worst tile</th><th>bound: image / worst tile"
              "</th><th>detects at 80 %: image / median tile / caustic region, share</th>"
              "<th>note</th></tr>")


# ---- Command line: the verdicts of a few cases ----
def case_inputs(ctx: Context, name: str, integrator: str):
    """``(scene, reference, options)`` for a closed-form case (the exact image, n = inf)
    or a matrix scene (Mitsuba's reference, as the matrix renders it)."""
    from rtref.validation import references as refs
    from rtref.validation.options import render_options
    from rtref.validation.scenes import loads_scene, scene_reference

    b = ctx.budget
    if name in refs.CASES:
        case = refs.CASES[name]
        exact, unc = case.exact(integrator, b.width, b.height)
        opts = render_options(ctx, integrator, dict(case.options), b.width, b.height)
        return loads_scene(case.xml), Estimate(exact, unc**2, math.inf), opts
    scene, ref, depth = scene_reference(ctx, name)
    return scene, ref, render_options(ctx, integrator, {"max_depth": depth}, b.width,
                                      b.height)


def main(argv=None) -> int:
    """``python -m rtref.validation.biased [--full] [CASE ...]``: print the verdicts."""
    import argparse
    import json
    import pickle
    import tempfile
    from pathlib import Path

    from rtref.validation.context import FULL, QUICK

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--full", action="store_true", help="the full suite's budget")
    ap.add_argument("cases", nargs="*", default=["mirror-image", "cornell-diffuse"])
    ap.add_argument("--integrators", default="photon,sppm")
    ap.add_argument("--cache", help="a pickle file keeping the renders between runs")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as out:
        ctx = Context(FULL if a.full else QUICK, out)
        if a.cache and Path(a.cache).exists():
            ctx.cache.update(pickle.loads(Path(a.cache).read_bytes()))
        for name in a.cases:
            for integ in a.integrators.split(","):
                try:
                    scene, ref, opts = case_inputs(ctx, name, integ)
                    v, _ = biased_verdict(ctx, scene, name, integ, ref, opts)
                    print(json.dumps(v.to_dict(), default=str), flush=True)
                finally:
                    if a.cache:  # renders and Mitsuba references, not scenes
                        keep = {k: x for k, x in ctx.cache.items()
                                if isinstance(x, (Estimate, np.ndarray))}
                        Path(a.cache).write_bytes(pickle.dumps(keep))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
