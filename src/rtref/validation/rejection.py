"""Measuring the comparison itself: how often it says ``different``.

A verdict with a stated false-positive rate is only as good as the measurement of that
rate. :func:`rejection_rate` runs :func:`rtref.validation.stats.compare` over many
independent seed pairs: with two renders of the same scene it measures the false-positive
rate, with a perturbed scene on one side it measures the detection rate (power).
:func:`spike_estimate` makes synthetic "renders" with the heavy tail that traps naive
tests (most samples near a base value, rare large spikes: a small bright light found by
few paths), from exact sufficient statistics, so thousands of them take seconds.
The report's calibration section (:mod:`rtref.validation.sections.calibration`) uses
them on rtref's renders.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import stats as sps

from rtref.validation.stats import Estimate, compare

__all__ = ["RejectionRate", "binomial_upper", "expected_spike_mean", "rejection_rate",
           "render_estimate", "spike_estimate"]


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


def main(argv: list[str] | None = None) -> int:
    """``python -m rtref.validation.rejection SCENE ...``: measured rejection rates.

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

    ap = argparse.ArgumentParser(prog="python -m rtref.validation.rejection")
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
