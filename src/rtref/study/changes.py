"""What changed between a report and an earlier one (``--baseline``): ``changes.json``.

Entries are ``{"kind", ...the run's or verdict's keys, "before", "after", "why"}``:

- ``verdict``: a verdict's status changed (matched by scene and integrator), or a verdict
  appeared or disappeared. These change the exit status.
- ``error``: a run's error (matched by scene, integrator, budget and seed) moved by more
  than :data:`Z` combined standard errors (the ``*_se`` of both reports: the pixels'
  spread, :mod:`rtref.study.analysis`) and by more than :data:`REL_FLOOR` of its value.
  The floor keeps float noise of identical renders out; the z bound keeps noise out.
- ``timing``: a run's execution time changed by more than a factor :data:`TIME_FACTOR`:
  this machine's timings vary 20-50 % between runs, so a smaller change is noise.
  Timing entries never change the exit status.

A report compared with itself has no entries; a renderer that changed its images by more
than their noise has ``error`` entries, and where that changes a verdict, ``verdict``
entries.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from rtref.scene.errors import SceneError

__all__ = ["REL_FLOOR", "TIME_FACTOR", "Z", "changes", "load_baseline"]

Z = 4.0
REL_FLOOR = 1e-6
TIME_FACTOR = 1.5
ERRORS = ("relmse", "relmse_trimmed", "mape", "flip")


def load_baseline(path) -> dict:
    """A previous report's ``summary.json`` (or its folder)."""
    p = Path(path)
    if p.is_dir():
        p = p / "summary.json"
    try:
        data = json.loads(p.read_text())
    except OSError as e:
        raise SceneError(f"--baseline {path}: cannot read {p} ({e.strerror})") from None
    except ValueError as e:
        raise SceneError(f"--baseline {path}: {p} is not JSON ({e})") from None
    if not isinstance(data, dict) or "verdicts" not in data:
        raise SceneError(f"--baseline {path}: {p} is not an rtref report's summary.json")
    return data


KEYS = ("scene", "paths", "integrator", "spp", "budget", "seed")  # what a run is


def _run_key(r: dict) -> tuple:
    return tuple(r.get(k) for k in KEYS)


def _run_keys(r: dict) -> dict:
    return {k: r[k] for k in KEYS if k in r}


def changes(before: dict, after: dict) -> list[dict]:
    """The entries (module docstring), verdicts first."""
    out = []
    bv = {(v["case"], v["integrator"], v["section"]): v for v in before.get("verdicts", [])}
    av = {(v["case"], v["integrator"], v["section"]): v for v in after.get("verdicts", [])}
    for key in sorted(set(bv) | set(av), key=str):
        b, a = bv.get(key), av.get(key)
        sb, sa = (b or {}).get("status"), (a or {}).get("status")
        if sb != sa:
            out.append({"kind": "verdict", "section": key[2], "scene": key[0],
                        "integrator": key[1], "before": sb, "after": sa,
                        "why": ("new verdict" if b is None else "verdict gone"
                                if a is None else f"status {sb} -> {sa}"
                                + (f" (p {b.get('p_value')} -> {a.get('p_value')})")),
                        "claim": (a or b).get("claim")})
    br = {_run_key(r): r for r in before.get("runs", [])}
    for r in after.get("runs", []):
        old = br.get(_run_key(r))
        if old is None:
            continue
        for m in ERRORS:
            x0, x1 = old.get(m), r.get(m)
            if x0 is None or x1 is None:
                continue
            se = math.hypot(old.get(f"{m}_se") or 0.0, r.get(f"{m}_se") or 0.0)
            d = abs(x1 - x0)
            if d > Z * se and d > REL_FLOOR * max(abs(x0), abs(x1)):
                out.append({"kind": "error", "metric": m, **_run_keys(r), "before": x0,
                            "after": x1, "why": f"{m} moved by {d:.3g}, {d / se:.1f} "
                            "standard errors" if se > 0 else f"{m} moved by {d:.3g} "
                            "(no noise: deterministic)"})
        t0, t1 = old.get("seconds"), r.get("seconds")
        if t0 and t1 and max(t1 / t0, t0 / t1) > TIME_FACTOR:
            out.append({"kind": "timing", **_run_keys(r), "before": t0, "after": t1,
                        "why": f"execution time x {t1 / t0:.2f} (beyond x {TIME_FACTOR} "
                        "either way)"})
    return out
