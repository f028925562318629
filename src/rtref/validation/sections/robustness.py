"""Report section: numerical robustness.

The hard cases of ``scenes/hard/`` (float32 against float64 and the analytic values,
:mod:`rtref.robustness.hard_cases`) and a bounded fuzzing run (:mod:`rtref.robustness.fuzz`:
20 cases or 60 s in the quick suite, 100 cases or 300 s in the full one, seed 0; every
tenth case of the full run through the command line).
"""

from __future__ import annotations

from rtref.robustness import fuzz, hard_cases
from rtref.validation.context import SectionResult, Verdict, esc
from rtref.validation.stated_power import state_power
from rtref.validation.verdict_table import table

__all__ = ["robustness"]


def robustness(ctx) -> SectionResult:
    """The hard cases and a bounded fuzzing run, as verdicts."""
    quick = ctx.budget.name == "quick"
    ctx.log("robustness: hard cases (float32 and float64)")
    results = hard_cases.run(quick=quick)
    count, seconds, cli = (20, 60.0, 0) if quick else (100, 300.0, 10)
    ctx.log(f"robustness: fuzzing ({count} cases, at most {seconds:.0f} s)")
    counts = fuzz.run(count, seconds, 0, cli_every=cli)
    verdicts = [Verdict("robustness", r["name"], "float32 vs float64",
                        "pass" if r["verdict"] == "pass" else "fail", r["notes"][:200],
                        measured={"f32_vs_f64_error": r["f32_vs_f64_error"]})
                for r in results]
    for v, r in zip(verdicts, results, strict=True):
        state_power(v, r["power_80"])
    bad = list(counts["failures"])
    verdicts.append(Verdict("robustness", "fuzzing", "loader and renderer",
                            "pass" if not bad else "fail",
                            "every case renders without NaN or ends in a located scene error",
                            measured={k: v for k, v in counts.items()
                                      if isinstance(v, (int, float))}))
    # A defect that breaks a share f of the generated cases goes unseen in all of them
    # with probability (1 - f)^cases.
    state_power(verdicts[-1], {"share of cases": 1 - 0.2 ** (1 / max(counts["cases"], 1))})
    rows = [[r["name"], r["verdict"], f"{r['f32_vs_f64_error']:.2e}", r["notes"]]
            for r in results]
    counted = ", ".join(f"{k} {v}" for k, v in counts.items() if isinstance(v, (int, float)))
    html = ("<p>Hard cases (<code>scenes/hard/</code>): float32 against float64 (largest "
            "pixel difference over the peak for deterministic cases, tolerance (512 + 8 "
            "kappa) ulp; the largest z of 4 x 4 pixel blocks for Monte Carlo ones) and "
            "the analytic values.</p>"
            + table(["case", "verdict", "f32 vs f64", "notes"], rows)
            + f"<p>Fuzzing (seed 0): {esc(counted)}.</p>"
            + "".join(f"<p>failure: {esc(str(f)[:300])}</p>" for f in bad))
    return SectionResult("robustness", "Numerical robustness", html,
                         {"hard_cases": results, "fuzz": {k: v for k, v in counts.items()
                                                          if k != "failures"}}, verdicts)
