"""Do two renders differ? Welch tests per pixel and over tiles, one verdict at rate alpha.

Each render is an :class:`Estimate`: per pixel and channel the mean of ``n`` independent
samples and the variance of that mean. :func:`compare` tests the null hypothesis "both
renders estimate the same image" with

1. a **per-pixel Welch test** for every pixel and channel (Welch 1947): ``t = (a - b) /
   sqrt(va + vb)`` with Welch-Satterthwaite degrees of freedom from each side's ``n``;
2. **tile tests** on the means of ``k x k`` tiles, then ``2k``, ``4k``, ... and the whole
   image: a tile mean averages the pixel differences, so a small smooth bias that no
   single pixel shows adds up (a 1 % brighter light moves every pixel by 1 %, far below
   one pixel's noise, but not below the whole image's);
3. a **multiple-testing correction**: Sidak's correction within each family (the pixel
   tests, one family per tile size; valid for two-sided tests of jointly normal statistics
   under any correlation, Sidak 1967, which covers the three correlated channels of a
   pixel), then Bonferroni across the families (valid under any dependence: the tile
   families reuse the same pixels). The verdict is ``different`` when the corrected
   p-value is at most ``alpha``; under the null that happens with probability <= alpha.

Each render's variances are first bounded from below (:mod:`rtref.validation.variance`):
a render that missed a rare path has a near-zero variance exactly where its mean is
too low, and a test trusting it reports false differences (the trap, and its measured
fix, are described there).

Bounded errors are not noise
----------------------------
Each :class:`Estimate` also carries a ``bound``, an error its mean may have
systematically (float32 rounding, a closed form's quadrature error, a declared
allowance; :mod:`rtref.validation.estimate` says how each is bounded). A difference
within the bounds is no evidence: every test first shrinks it toward 0,
``d' = sign(d) max(|d| - B, 0)`` with ``B = bound_test + bound_ref``, a tile's ``B``
being the mean of its pixels'; the level stays alpha.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats as sps

# Estimate and its rounding bound live in estimate.py; they are imported from here too.
from rtref.validation.estimate import ASSUMED_SAMPLES, Estimate, rounding_bound
from rtref.validation.variance import cross_floor, cross_ratio, local_floor, resolution

__all__ = ["ASSUMED_SAMPLES", "POWER", "Comparison", "Estimate", "compare", "detectable_shift",
           "rounding_bound", "tile_sizes", "welch"]

POWER = 0.8  # the detection probability at which power is stated


@dataclass
class Comparison:
    """The outcome of :func:`compare` (see the module docstring for the tests)."""

    verdict: str  # "same" or "different"
    p_value: float  # p-value of the combined test (the verdict's)
    alpha: float  # the stated false-positive rate of the verdict
    test: str  # one line naming the test(s) and correction
    pixel_p: np.ndarray  # (H, W): Sidak over the 3 channels of each pixel
    z: np.ndarray  # (H, W): signed z of the pixel's most significant channel
    block_p: np.ndarray  # (ceil(H/k), ceil(W/k)): Sidak over the 3 channels of a tile
    metrics: dict[str, float] = field(default_factory=dict)
    family_p: dict[str, float] = field(default_factory=dict)  # Sidak p of each family
    channel_p: np.ndarray | None = None  # (H, W, 3) per-pixel, per-channel p-values
    channel_z: np.ndarray | None = None  # (H, W, 3) per-pixel, per-channel signed z
    # "image": a relative error of the image's mean that the verdict finds with
    # probability at least POWER (its whole-image family alone finds it with POWER);
    # None for a black reference.
    power: dict[str, float | None] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """A JSON-able summary (no arrays)."""
        return {
            "verdict": self.verdict,
            "p_value": float(self.p_value),
            "alpha": float(self.alpha),
            "test": self.test,
            "family_p": {k: float(v) for k, v in self.family_p.items()},
            "pixels": int(self.pixel_p.size),
            "pixels_rejected_at_alpha": int(np.sum(self.pixel_p <= self.alpha)),
            # Exact pixels that differ have |z| = inf: counted apart, so JSON stays finite.
            "exact_pixels_differing": int(np.sum(np.isinf(self.z))),
            "max_abs_finite_z": float(np.max(np.abs(self.z), initial=0.0,
                                             where=np.isfinite(self.z))),
            "metrics": {k: float(v) for k, v in self.metrics.items()},
            "power_80": dict(self.power),
        }


# ---- The Welch test ----


def welch(d: np.ndarray, va: np.ndarray, vb: np.ndarray, dof_a: float, dof_b: float,
          exact: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided Welch t test of a difference of means; returns ``(p, z)``.

    Parameters
    ----------
    d : numpy.ndarray
        Differences of the means, ``a - b`` (:func:`compare` passes them shrunk by their
        bounds: an exact difference within its bound is 0 and gives p = 1).
    va, vb : numpy.ndarray
        Variances of the two means (not of one sample).
    dof_a, dof_b : float or numpy.ndarray
        Degrees of freedom of each variance estimate (``n - 1`` for a sample variance).
    exact : numpy.ndarray, optional
        Where the difference is exact (both renders' samples all identical); default
        ``va + vb == 0``. There ``d = 0`` gives p = 1, any other ``d`` p = 0.

    Returns
    -------
    p : numpy.ndarray
        ``2 * P(T_nu > |t|)`` with ``t = d / sqrt(va + vb)`` and the Welch-Satterthwaite
        ``nu = (va + vb)^2 / (va^2 / dof_a + vb^2 / dof_b)``: exactly SciPy's
        ``ttest_ind(equal_var=False)`` for raw samples.
    z : numpy.ndarray
        The signed standard-normal quantile with the same two-sided p (``t`` itself for
        infinite ``nu``), for maps; +-inf where an exact pixel differs.
    """
    V = va + vb
    exact = (V <= 0) if exact is None else (exact | (V <= 0))
    Vs = np.where(exact, 1.0, V)
    t = d / np.sqrt(Vs)
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va * va / dof_a + vb * vb / dof_b
        nu = np.where(denom > 0, Vs * Vs / np.where(denom > 0, denom, 1.0), np.inf)
    nu = np.where(np.isfinite(nu), nu, np.inf)
    p = np.where(np.isinf(nu), 2 * sps.norm.sf(np.abs(t)), 2 * sps.t.sf(np.abs(t), nu))
    # The z of the same p; where p underflows, |t| is a lower bound that keeps maps finite.
    z = np.where(p > 0, sps.norm.isf(np.clip(p, 1e-300, 1) / 2), np.abs(t))
    z = np.sign(t) * np.maximum(z, 0.0)
    differs = exact & (d != 0)
    p = np.where(exact, np.where(differs, 0.0, 1.0), p)
    z = np.where(exact, np.where(differs, np.copysign(np.inf, d), 0.0), z)
    return p, z


def sidak(p_min: np.ndarray | float, m: int) -> np.ndarray | float:
    """Sidak's family p-value of the smallest of ``m`` p-values: ``1 - (1 - p)^m``."""
    with np.errstate(divide="ignore"):
        return -np.expm1(m * np.log1p(-np.minimum(p_min, 1.0)))


def tile_sizes(shape: tuple[int, int], block: int) -> list[int]:
    """Tile sides ``block, 2 block, 4 block, ...`` below the image, then the whole image."""
    big = max(shape)
    sizes, k = [], block
    while k < big:
        sizes.append(k)
        k *= 2
    sizes.append(big)
    return sizes


def _tile_sum(x: np.ndarray, k: int) -> np.ndarray:
    """Sums over ``k x k`` tiles of an ``(H, W, C)`` array; edge tiles may be partial."""
    H, W, C = x.shape
    Hp, Wp = -(-H // k) * k, -(-W // k) * k
    pad = np.zeros((Hp, Wp, C))
    pad[:H, :W] = x
    return pad.reshape(Hp // k, k, Wp // k, k, C).sum(axis=(1, 3))


def shrink(d: np.ndarray, bound: np.ndarray | float) -> np.ndarray:
    """``sign(d) max(|d| - bound, 0)``: the part of a difference its bound cannot explain."""
    return np.sign(d) * np.maximum(np.abs(d) - bound, 0.0)


def _tile_test(d, B, va, vb, test: Estimate, ref: Estimate, k: int,
               rho: np.ndarray | None):
    """Welch test of each tile's mean difference: ``(p, z, V, nu)`` of shape
    (H/k, W/k, 3), with ``V`` the difference's variance and ``nu`` its dof.

    The variances are the tiles' sums of the pixels' own ones; the cross floor applies
    to those sums (a tile's total is known far better than one pixel's, so the floor
    costs little power there, yet it still catches a tile whose rare paths one render
    missed altogether). The bound ``B`` is a bias's, not noise: the tile mean's bound is
    the mean of its pixels' bounds, which shrinks the tile's mean difference first.
    """
    dof_a, dof_b = test.dof, ref.dof
    ones = np.ones(d.shape[:2] + (1,))
    count = _tile_sum(ones, k)
    D = shrink(_tile_sum(d, k) / count, _tile_sum(B, k) / count)
    Va, Vb = _tile_sum(va, k) / count**2, _tile_sum(vb, k) / count**2
    # Welch-Satterthwaite for a sum of independent variance estimates, per side.
    with np.errstate(divide="ignore", invalid="ignore"):
        fa = _tile_sum(va * va / dof_a, k) / count**4
        fb = _tile_sum(vb * vb / dof_b, k) / count**4
        dof_ta = np.where(fa > 0, Va * Va / np.where(fa > 0, fa, 1), np.inf)
        dof_tb = np.where(fb > 0, Vb * Vb / np.where(fb > 0, fb, 1), np.inf)
    Va, dof_ta, Vb, dof_tb = cross_floor(Va, dof_ta, Vb, dof_tb, rho)
    p, z = welch(D, Va, Vb, dof_ta, dof_tb)
    V = Va + Vb
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = V * V / (Va * Va / dof_ta + Vb * Vb / dof_tb)
    return p, z, V, np.where(np.isfinite(nu), nu, np.inf)


def detectable_shift(crit, dof) -> np.ndarray:
    """The shift (in standard deviations) a t test with ``dof`` detects with
    probability :data:`POWER` at the critical value ``crit``: the noncentrality of the
    noncentral t whose upper tail beyond ``crit`` is POWER (the estimated variance's
    own noise counts, which ``crit + t_0.8`` would ignore)."""
    from scipy.optimize import brentq

    crit, dof = np.broadcast_arrays(np.asarray(crit, np.float64), np.asarray(dof, np.float64))
    out = np.empty(np.shape(crit))
    for i, (c, d) in enumerate(zip(np.ravel(crit), np.ravel(dof), strict=True)):
        if not (np.isfinite(c) and d >= 1):  # no variance estimate to speak of
            out.flat[i] = np.inf
            continue
        if d >= 1e4:  # the noncentral t is the normal
            out.flat[i] = c + sps.norm.ppf(POWER)
            continue
        try:
            out.flat[i] = brentq(lambda m, c=c, d=d: sps.nct.sf(c, d, m) - POWER, 0.0,
                                 min(50.0 * c + 50.0, 1e6))
        except ValueError:  # the series fails far out: beyond any useful power
            out.flat[i] = np.inf
    return out


def z_power(rel_se, level: float) -> float:
    """The relative error a two-sided z test at ``level`` finds with probability at
    least :data:`POWER`: ``(z_(1 - level/2) + z_POWER) rel_se``. ``rel_se``: the relative
    standard errors of quantities that all shift by the same relative error (the
    channels of one power, say); the most precise one finding it suffices."""
    return float((sps.norm.isf(level / 2) + sps.norm.ppf(POWER)) * np.min(rel_se))


def rate_power(trials: int, alpha: float, level: float) -> float:
    """The true rejection rate at which a calibration check fails with probability
    :data:`POWER`: the check counts ``k`` rejections in ``trials`` and fails when
    ``P(Binomial(trials, alpha) >= k) <= level``."""
    from scipy.optimize import brentq

    k = int(sps.binom.isf(level, trials, alpha)) + 1  # the fewest rejections that fail
    while k > 1 and sps.binom.sf(k - 2, trials, alpha) <= level:
        k -= 1
    while sps.binom.sf(k - 1, trials, alpha) > level:
        k += 1
    if k > trials:
        return math.inf
    return float(brentq(lambda r: sps.binom.sf(k - 1, trials, r) - POWER, alpha, 1.0))


# ---- The combined test ----


def compare(test: Estimate, ref: Estimate, alpha: float = 0.01, block: int = 8, *,
            cross: str = "scaled", local: int = 2, metrics: bool = True) -> Comparison:
    """Decide whether two renders differ, at false-positive rate ``alpha``.

    Parameters
    ----------
    test, ref : Estimate
        The two renders (the roles only matter for the descriptive metrics, which take
        ``ref`` as the reference).
    alpha : float
        The verdict's false-positive rate: P(``different`` | same image) <= alpha.
    block : int
        Side of the smallest tiles; tiles double up to the whole image.
    cross : {"scaled", "n", "none"}
        The cross floor from the other render's variance (module docstring); ``True``
        and ``False`` mean ``"scaled"`` and ``"none"``.
    local : int
        Radius of the neighbourhood-mean variance floor (0: off).
    metrics : bool
        Also compute relMSE, SMAPE, FLIP and CIEDE2000 (:mod:`rtref.validation.metrics`).

    Returns
    -------
    Comparison
    """
    if test.mean.shape != ref.mean.shape:
        raise ValueError(f"compare: image shapes differ: test {test.mean.shape}, "
                         f"ref {ref.mean.shape}")
    if not 0 < alpha < 1:
        raise ValueError(f"compare: alpha must be in (0, 1), got {alpha}")
    if block < 1:
        raise ValueError(f"compare: block must be >= 1, got {block}")
    cross = {True: "scaled", False: "none"}.get(cross, cross)
    if cross not in ("scaled", "n", "none"):
        raise ValueError(f"compare: cross must be 'scaled', 'n' or 'none', got {cross!r}")
    d = test.mean - ref.mean
    # Both renders' systematic error bounds (float32 rounding, declared allowances):
    # a difference within them is no evidence (module docstring).
    B = np.broadcast_to(np.asarray(test.bound + ref.bound, dtype=np.float64), d.shape)

    # Per pixel and channel, then Sidak over the 3 channels for the (H, W) map.
    res_a, res_b = resolution(test), resolution(ref)
    va0, vb0 = np.maximum(test.var, res_a), np.maximum(ref.var, res_b)
    va, dof_a = local_floor(va0, test.dof, local)
    vb, dof_b = local_floor(vb0, ref.dof, local)
    rho = cross_ratio(test, ref, cross)
    va, dof_a, vb, dof_b = cross_floor(va, dof_a, vb, dof_b, rho)
    # Where every sample of both renders was the same, both claim certainty: only the
    # float32 resolution applies, no floor from noisier neighbours (module docstring).
    # A closed form (n = inf) has no samples: against it, a render's zero variance is
    # the trap's own case (every sample missed what lies in the pixel) and keeps the
    # neighbourhood floor.
    certain = (test.var <= 0) & (ref.var <= 0) & (not math.isinf(test.n)) & (
        not math.isinf(ref.n))
    va, vb = np.where(certain, res_a, va), np.where(certain, res_b, vb)
    dof_a = np.where(certain, test.dof, dof_a)
    dof_b = np.where(certain, ref.dof, dof_b)
    p3, z3 = welch(shrink(d, B), va, vb, dof_a, dof_b)
    pixel_p = sidak(p3.min(axis=-1), 3)
    pick = np.argmax(np.abs(z3), axis=-1)[..., None]
    z = np.take_along_axis(z3, pick, axis=-1)[..., 0]
    family_p = {"pixels": float(sidak(p3.min(), p3.size))}

    # Tiles of every size; the smallest ones give the block map.
    block_p = None
    for k in tile_sizes(test.shape, block):
        pt, _, V, nu = _tile_test(d, B, va0, vb0, test, ref, k, rho)
        if block_p is None:
            block_p = sidak(pt.min(axis=-1), 3)
        family_p[f"tiles {k}"] = float(sidak(pt.min(), pt.size))

    # Bonferroni across the families.
    p_value = min(1.0, len(family_p) * min(family_p.values()))
    # Power: the difference of the whole image's mean, relative to the reference's,
    # that its family alone finds with probability POWER (in its most sensitive
    # channel, at that family's level: Sidak over 3 channels), beyond the mean error
    # bound that the family's difference first uses up. The tile families see such a
    # difference too, so the verdict finds it at least as often. None for a black
    # reference (no relative error to speak of).
    level = -math.expm1(math.log1p(-alpha / len(family_p)) / 3)
    shift = detectable_shift(sps.t.isf(level / 2, nu[0, 0]), nu[0, 0]) * np.sqrt(V[0, 0])
    shift = shift + B.mean(axis=(0, 1))
    scale = np.abs(ref.mean.mean(axis=(0, 1)))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(scale > 0, shift / np.where(scale > 0, scale, 1.0), np.inf)
    best = float(np.min(rel))
    power = {"image": best if math.isfinite(best) else None}
    floors = [f for f, on in ((f"cross ({cross})", cross != "none"),
                                     (f"local r={local}", local > 0)) if on]
    sizes = ", ".join(str(k) for k in tile_sizes(test.shape, block))
    name = (f"Welch t per pixel and channel and on tile means ({sizes} px), each "
            "difference first shrunk by both renders' error bounds (float32 rounding, "
            f"declared allowances); variance floors: {', '.join(floors) or 'none'}; "
            f"Sidak within each of "
            f"{len(family_p)} families, Bonferroni across them")
    result = Comparison(
        verdict="different" if p_value <= alpha else "same", p_value=p_value,
        alpha=alpha, test=name, pixel_p=pixel_p, z=z, block_p=block_p,
        family_p=family_p, channel_p=p3, channel_z=z3, power=power)
    if metrics:
        from rtref.validation import metrics as m

        result.metrics = m.all_metrics(test.mean, ref.mean)
    return result
