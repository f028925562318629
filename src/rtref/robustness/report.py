"""The validation report's robustness section (issue 11), in Markdown.

``section(quick=True)`` runs the hard cases (:func:`rtref.robustness.hard_cases.run`) and
a bounded fuzzing run (:func:`rtref.robustness.fuzz.run`: 20 cases or 60 s when quick,
300 cases or 900 s otherwise, seed 0) and returns the verdicts, the float32-versus-float64
errors and the fuzzing counts.
"""

from __future__ import annotations

from rtref.robustness import fuzz, hard_cases

COUNT_KEYS = ("cases", "generated", "mutated", "cli", "rendered", "overflow", "scene_error",
              *fuzz.FAILURES, "seconds")


def section(quick: bool = True, seed: int = 0) -> str:
    results = hard_cases.run(quick=quick)
    count, seconds, cli = (20, 60.0, 0) if quick else (300, 900.0, 10)
    counts = fuzz.run(count, seconds, seed, cli_every=cli)
    passed = sum(r["verdict"] == "pass" for r in results)
    lines = [
        "## Robustness",
        "",
        f"Hard cases (`scenes/hard/`): {passed} of {len(results)} pass in float32. "
        "Deterministic cases: float32 against float64 as the largest pixel difference over "
        "the peak (tolerance (512 + 8 kappa) ULP); Monte Carlo cases: the largest z of 4 x 4 "
        "pixel blocks (limit 4.5).",
        "",
        hard_cases.table(results),
        "",
        f"Fuzzing (seed {seed}): " + ", ".join(f"{k} {counts[k]}" for k in COUNT_KEYS) + ".",
        "Mutations: " + ", ".join(f"{k} {v}" for k, v in sorted(counts["by_mutation"].items()))
        + ".",
    ]
    for source, outcome, detail, _ in counts["failures"]:
        lines.append(f"- failure: {source}: {outcome}: {detail[:200]}")
    return "\n".join(lines) + "\n"
