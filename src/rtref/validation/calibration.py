"""Measuring the comparison itself: its false-positive rate and what it detects.

A verdict with a stated false-positive rate is only as good as the measurement of that
rate. :func:`rejection_rate` runs :func:`rtref.validation.stats.compare` over many
independent seed pairs: with two renders of the same scene it measures the false-positive
rate, with a perturbed scene on one side it measures the detection rate (power).
:func:`spike_estimate` makes synthetic "renders" with the heavy tail that traps naive
tests (most samples near a base value, rare large spikes: a small bright light found by
few paths), from exact sufficient statistics, so thousands of them take seconds.

The report's section (:func:`calibration`): the verdict's false-positive rate, measured
on pairs of rtref renders that differ only in the seed, and its power: a 2 % change of
one object's colour and a 1 % change of a light's intensity, at rtref's default budget
(256 x 192, 16 spp) in the full suite; then the same at scale on cheap renders, with
intervals, and power curves beside Mitsuba's render-test rule
(:mod:`rtref.validation.power`).
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import stats as sps

from rtref.validation.context import (
    Context,
    SectionResult,
    Verdict,
    esc,
    fmt,
    histogram_svg,
    status_cell,
)
from rtref.validation.stats import Estimate, compare, rate_power
from rtref.validation.suites import state_power

__all__ = ["RejectionRate", "binomial_upper", "calibration", "expected_spike_mean",
           "rejection_rate", "render_estimate", "spike_estimate"]


@dataclass
class RejectionRate:
    """How often :func:`compare` said ``different`` over independent trials.

    ``ci`` is the two-sided 95 % Clopper-Pearson interval of the true rate.
    """

    rejections: int
    trials: int
    alpha: float
    p_values: list[float] = field(default_factory=list)

    @property
    def rate(self) -> float:
        return self.rejections / self.trials

    @property
    def ci(self) -> tuple[float, float]:
        k, n = self.rejections, self.trials
        lo = 0.0 if k == 0 else float(sps.beta.ppf(0.025, k, n - k + 1))
        hi = 1.0 if k == n else float(sps.beta.ppf(0.975, k + 1, n - k))
        return lo, hi

    def to_dict(self) -> dict:
        lo, hi = self.ci
        return {"rejections": self.rejections, "trials": self.trials, "rate": self.rate,
                "ci95": [lo, hi], "alpha": self.alpha}


def binomial_upper(trials: int, rate: float, false_failure: float) -> int:
    """The largest rejection count a test may allow: ``P(X > k) <= false_failure`` for
    ``X ~ Binomial(trials, rate)``; a check ``rejections <= k`` of a procedure whose
    true rate is at most ``rate`` then fails with probability at most ``false_failure``."""
    return int(sps.binom.isf(false_failure, trials, rate))


def rejection_rate(make_test: Callable[[int], Estimate], make_ref: Callable[[int], Estimate],
                   trials: int, alpha: float = 0.01, first_seed: int = 0,
                   **compare_options) -> RejectionRate:
    """Compare ``make_test(s)`` with ``make_ref(s + 1)`` for ``trials`` seed pairs.

    Parameters
    ----------
    make_test, make_ref : callable
        ``seed -> Estimate``; different seeds must give independent renders. The pairs
        use seeds ``(first_seed + 2 i, first_seed + 2 i + 1)``, so no seed is reused.
    trials : int
        Number of independent pairs.
    alpha : float
        The verdict's nominal false-positive rate.
    **compare_options
        Passed to :func:`compare` (``block``, ``cross``, ``local``).

    Returns
    -------
    RejectionRate
        The false-positive rate if both callables render the same scene, the detection
        rate if one is perturbed.
    """
    compare_options.setdefault("metrics", False)
    count, ps = 0, []
    for i in range(trials):
        s = first_seed + 2 * i
        result = compare(make_test(s), make_ref(s + 1), alpha=alpha, **compare_options)
        count += result.verdict == "different"
        ps.append(result.p_value)
    return RejectionRate(count, trials, alpha, ps)


def render_estimate(scene, seed: int, **options) -> Estimate:
    """One rtref render as an :class:`Estimate`: the film's mean, variance of the mean
    and spp (``rtref.rendering.render.render_result(scene, seed=seed, **options)``)."""
    from rtref.rendering.render import render_result

    film = render_result(scene, seed=seed, **options).film
    return Estimate(np.asarray(film.image), np.asarray(film.variance), film.spp,
                    dof=film.variance_dof)


def spike_estimate(seed: int, shape: tuple[int, int], n: int, p: float = 0.05,
                   spike: float = 20.0, base: float | np.ndarray = 0.5,
                   sigma: float = 0.1) -> Estimate:
    """A synthetic render: each pixel the mean of ``n`` heavy-tailed samples.

    Each sample is ``base + g + spike * B`` per channel, with ``g ~ N(0, sigma^2)``
    independent per channel and ``B ~ Bernoulli(p)`` shared by the three channels (a
    path that finds the light brightens all of them; the spike is scaled by
    ``(1, 0.9, 0.75)`` across R, G, B). The true pixel mean is ``base + p * spike``.
    Instead of drawing ``n`` samples the function draws their sufficient statistics
    exactly: the spike count ``k ~ Binomial(n, p)``, and for the ``k`` spike samples and
    the ``n - k`` others the sums (normal) and within-group sums of squares
    (``sigma^2 chi^2``); the sample variance follows from the two groups' means.

    Parameters
    ----------
    seed : int
        Random seed (``numpy.random.default_rng``).
    shape : tuple of int
        ``(H, W)``.
    n : int
        Samples per pixel (>= 2).
    p, spike : float
        Probability and size of a spike.
    base : float or numpy.ndarray
        The non-spike mean: a number or an ``(H, W, 3)`` image (e.g. to add a bias).
    sigma : float
        Standard deviation of the non-spike samples.

    Returns
    -------
    Estimate
        ``mean``, ``var`` (the sample variance over ``n``) and ``n``.
    """
    rng = np.random.default_rng(seed)
    H, W = shape
    k = rng.binomial(n, p, size=(H, W, 1)).astype(np.float64)
    k = np.broadcast_to(k, (H, W, 3))
    scale = spike * np.array([1.0, 0.9, 0.75])
    base = np.broadcast_to(np.asarray(base, dtype=np.float64), (H, W, 3))

    def group(m: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sum and within-group sum of squares of ``m`` samples ``offset + g``."""
        total = m * offset + rng.normal(size=m.shape) * sigma * np.sqrt(m)
        ss = sigma**2 * rng.chisquare(np.maximum(m - 1, 1))
        return total, np.where(m > 1, ss, 0.0)

    sum0, ss0 = group(n - k, base)
    sum1, ss1 = group(k, base + scale)
    mean = (sum0 + sum1) / n
    with np.errstate(invalid="ignore", divide="ignore"):
        m0 = np.where(k < n, sum0 / np.maximum(n - k, 1), 0.0)
        m1 = np.where(k > 0, sum1 / np.maximum(k, 1), 0.0)
    ss = ss0 + ss1 + (n - k) * (m0 - mean) ** 2 + k * (m1 - mean) ** 2
    return Estimate(mean, ss / (n - 1) / n, n)


def expected_spike_mean(p: float = 0.05, spike: float = 20.0,
                        base: float = 0.5) -> np.ndarray:
    """The true per-channel mean of :func:`spike_estimate`'s pixels."""
    return base + p * spike * np.array([1.0, 0.9, 0.75])



# ---- The report's calibration section ----
def calibration(ctx: Context) -> SectionResult:
    """False-positive rate over seed pairs, and detection of small changes."""
    from rtref.validation.matrix import load_scene
    quick = ctx.budget.name == "quick"
    alpha = ctx.budget.alpha
    pairs = 20 if quick else 40
    # rtref's default budget (Options): 256 x 192, 16 spp, in both suites.
    W, H, spp = 256, 192, 16
    fp_rows, verdicts, summary = [], [], {"false_positive": {}, "detection": {}}
    for name in ("cornell-diffuse", "glass-under-area-light"):
        scene = load_scene(name)
        ps = []
        for i in range(pairs):
            ctx.log(f"calibration {name}: seed pair {i + 1}/{pairs}")
            a, _ = ctx.rtref(scene, integrator="path", spp=spp, width=W, height=H,
                             seed=100 + 2 * i, aa="stochastic")
            b, _ = ctx.rtref(scene, integrator="path", spp=spp, width=W, height=H,
                             seed=101 + 2 * i, aa="stochastic")
            ps.append(compare(a, b, alpha=alpha, metrics=False).p_value)
        ps = np.asarray(ps)
        rate = float(np.mean(ps <= alpha))
        # Under the null, the count of rejections is Binomial(pairs, <= alpha): the
        # check fails when P(count >= observed) < alpha.
        k = int(np.sum(ps <= alpha))
        from scipy.stats import binom

        p_excess = float(binom.sf(k - 1, pairs, alpha)) if k > 0 else 1.0
        v = Verdict("calibration", name, "path",
                    "pass" if p_excess > alpha else "fail",
                    f"seed pairs rejected at most at the nominal rate {alpha}", p_excess,
                    alpha, {"pairs": pairs, "rejected": k, "rate": rate,
                            "rate_at_0.05": float(np.mean(ps <= 0.05)),
                            "rate_at_0.1": float(np.mean(ps <= 0.1))})
        state_power(v, {"false-positive rate": rate_power(pairs, alpha, alpha)})
        verdicts.append(v)
        summary["false_positive"][name] = v.measured
        fp_rows.append(f"<tr><td>{esc(name)}</td>{status_cell(v)}<td>{k} / {pairs}</td>"
                       f"<td>{fmt(v.measured['rate_at_0.05'])}</td>"
                       f"<td>{fmt(v.measured['rate_at_0.1'])}</td>"
                       f"<td>{histogram_svg(ps, bins=10)}</td></tr>")
    det_rows = []
    trials = 3 if quick else 10
    base = load_scene(DETECT_SCENE)
    for label, change in (("2 % colour of the red sphere", _colour_change),
                          ("1 % intensity of the key light", _light_change)):
        mod = change(copy.deepcopy(base))
        hits, ps, shifts, same, power = 0, [], [], [], []
        for i in range(trials):
            ctx.log(f"calibration detection: {label} {i + 1}/{trials}")
            a = _reference(ctx, DETECT_SCENE, base, i, REF_FACTOR * spp, W, H)
            b, _ = ctx.rtref(mod, integrator="path", spp=spp, width=W, height=H,
                             seed=301 + 2 * i, aa="stochastic")
            c = compare(b, a, alpha=alpha, metrics=False)
            hits += c.verdict == "different"
            ps.append(c.p_value)
            power.append(c.power["image"])
            shifts.append(float(b.mean.sum() / a.mean.sum() - 1))
            key = ("calibration-same", i)
            if key not in ctx.cache:
                ctx.cache[key] = ctx.rtref(base, integrator="path", spp=spp, width=W,
                                           height=H, seed=302 + 2 * i, aa="stochastic")[0]
            same.append(compare(b, ctx.cache[key], alpha=alpha, metrics=False).p_value)
        v = Verdict("calibration", DETECT_SCENE, "path",
                    "pass" if hits == trials else "fail", f"detects a {label}",
                    float(np.max(ps)), alpha, {"trials": trials, "detected": hits,
                                               "p_values": [float(p) for p in ps],
                                               "image_mean_shift": shifts,
                                               "p_values_same_budget": same})
        # Each trial's comparison states what it finds; the check needs all of them.
        state_power(v, {"image": float(np.median(power))})
        verdicts.append(v)
        summary["detection"][label] = v.measured
        det_rows.append(f"<tr><td>{esc(label)}</td>{status_cell(v)}<td>{hits} / {trials}"
                        f"</td><td>{esc(', '.join(f'{p:.1e}' for p in ps))}</td>"
                        f"<td>{esc(', '.join(f'{x:+.2%}' for x in shifts))}</td>"
                        f"<td>{esc(', '.join(f'{p:.1e}' for p in same))}</td></tr>")
    # The smallest light change the verdict detects in every trial, in a noisy scene
    # (mirror spheres, a recessed ceiling: heavy-tailed path contributions).
    sweep_rows, sweep = [], {}
    noisy = load_scene(NOISY_SCENE)
    stated = []  # each comparison's own power (rtref.validation.stats.compare)
    for scale in (0.01, 0.02, 0.05, 0.1):
        mod = _light_change(copy.deepcopy(noisy), scale)
        found = 0
        for i in range(trials):
            ctx.log(f"calibration detection sweep: light +{scale:.0%} {i + 1}/{trials}")
            b, _ = ctx.rtref(mod, integrator="path", spp=spp, width=W, height=H,
                             seed=501 + 2 * i, aa="stochastic")
            ref = _reference(ctx, NOISY_SCENE, noisy, i, REF_FACTOR * spp, W, H)
            c = compare(b, ref, alpha=alpha, metrics=False)
            found += c.verdict == "different"
            if c.power["image"] is not None:
                stated.append(c.power["image"])
        sweep[str(scale)] = found / trials
        sweep_rows.append(f"<tr><td>+{scale:.0%}</td><td>{found} / {trials}</td></tr>")
    detected = [float(k) for k, r in sweep.items() if r == 1.0]
    summary["detection_sweep"] = {"scene": NOISY_SCENE,"light_scale_detection_rate": sweep,
                                  "smallest_always_detected": min(detected) if detected
                                  else None,
                                  "stated_power_80": {"median": float(np.median(stated)),
                                                      "max": float(np.max(stated))}}
    body = (
        f"<p>Budget: {W} x {H}, {spp} spp, path tracer (rtref's default). alpha = "
        f"{alpha}.</p><h3>False positives</h3>"
        f"<p>{pairs} pairs of renders differing only in the seed. The check fails when so "
        "many rejections would occur with probability below alpha at the nominal rate "
        "(binomial tail).</p><table><tr><th>scene</th><th>verdict</th><th>rejected at "
        "alpha</th><th>rate at 0.05</th><th>rate at 0.1</th><th>p histogram</th></tr>"
        + "".join(fp_rows) + f"</table><h3>Detection</h3><p>{DETECT_SCENE}: the changed "
        f"scene at the default budget against the original at {REF_FACTOR} x the spp "
        f"(a reference), different seeds, {trials} trials each; the last column compares "
        "with the original at the default budget too (both renders noisy).</p><table>"
        "<tr><th>change</th><th>verdict</th><th>detected</th><th>p-values</th><th>image "
        "mean shift (incl. noise)</th><th>p, both at the default budget</th></tr>"
        + "".join(det_rows) + "</table><h3>Smallest detected change in a noisy scene"
        f"</h3><p>{NOISY_SCENE} (mirror spheres, a point light, a recessed ceiling): the "
        f"light's intensity scaled up, {trials} trials against {REF_FACTOR} x references."
        f" The comparisons' stated power (an image-wide error each finds with probability"
        f" at least 80 %): median {np.median(stated):.2%}, at most {np.max(stated):.2%}."
        "</p><table><tr><th>change</th><th>detected</th></tr>" + "".join(sweep_rows)
        + "</table>")
    from rtref.validation.power import false_positives, power_curves

    fp_verdicts, summary["at_scale"], fp_body = false_positives(ctx)
    summary["power_curves"], power_body = power_curves(ctx)
    return SectionResult("calibration", "Calibration of the verdict",
                         body + fp_body + power_body, summary, verdicts + fp_verdicts)


REF_FACTOR = 16  # the detection reference's spp over the default budget's
DETECT_SCENE = "bench-diffuse"  # diffuse spheres, two point lights
NOISY_SCENE = "11-cornell-point"


def _reference(ctx: Context, name: str, scene, i: int, spp: int, W: int, H: int):
    key = ("calibration-ref", name, i)
    if key not in ctx.cache:
        ctx.cache[key] = ctx.rtref(scene, integrator="path", spp=spp, width=W, height=H,
                                   seed=300 + 2 * i, aa="stochastic")[0]
    return ctx.cache[key]


def _colour_change(scene):
    obj = next(o for o in scene.objects if getattr(o, "name", None) == "red")
    obj.surface.color = tuple(1.02 * c for c in obj.surface.color)
    return scene


def _light_change(scene, scale: float = 0.01):
    scene.lights[0].intensity *= 1 + scale
    return scene


def main(argv: list[str] | None = None) -> int:
    """``python -m rtref.validation.calibration SCENE ...``: measured rejection rates.

    Renders ``--pairs`` independent seed pairs of SCENE with rtref (test at ``--spp``,
    reference at ``--ref-spp``) and prints how often the floored test and the naive one
    (each render's own variance) say ``different`` at ``--alpha``; with ``--replace OLD
    NEW`` the test side renders the scene text with OLD replaced by NEW (a perturbation:
    then the rate is the detection rate).
    """
    import argparse
    import time
    from pathlib import Path

    import rtref

    ap = argparse.ArgumentParser(prog="python -m rtref.validation.calibration")
    ap.add_argument("scene", type=Path)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--ref-spp", type=int, default=512)
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--height", type=int, default=48)
    ap.add_argument("--integrator", default="path")
    ap.add_argument("--alpha", type=float, default=0.01)
    ap.add_argument("--replace", nargs=2, metavar=("OLD", "NEW"))
    args = ap.parse_args(argv)
    text = args.scene.read_text()
    ref_scene = rtref.loads(text, base_dir=args.scene.parent)
    test_scene = ref_scene
    if args.replace:
        if args.replace[0] not in text:
            ap.error(f"--replace: {args.replace[0]!r} is not in {args.scene}")
        test_scene = rtref.loads(text.replace(*args.replace), base_dir=args.scene.parent)
    opts = {"width": args.width, "height": args.height, "integrator": args.integrator}

    def make(scene, spp):
        return lambda s: render_estimate(scene, s, spp=spp, **opts)

    t0 = time.perf_counter()
    for label, kw in (("floored", {}), ("naive", {"cross": "none", "local": 0})):
        r = rejection_rate(make(test_scene, args.spp), make(ref_scene, args.ref_spp),
                           args.pairs, alpha=args.alpha, **kw)
        lo, hi = r.ci
        print(f"{label}: {r.rejections}/{r.trials} 'different' at alpha {args.alpha:g} "
              f"(95 % CI {lo:.3f}-{hi:.3f}); {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
