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

The variance trap, and the floors that close it
------------------------------------------------
A render that happened to miss a rare path in a pixel (a small bright light seen through
a glossy bounce, a caustic) has there both a low mean *and* a near-zero variance
estimate: mean and variance estimates of a heavy-tailed estimator are correlated. A
test that trusts each render's own variance then reports confident differences that are
only noise. Two floors bound each side's variance from evidence independent of its own mean:

* ``cross`` (the other render's variance): ``va >= rho * vb`` and ``vb >= va / rho``.
  With ``cross="scaled"`` (the default) ``rho = sum(va) / sum(vb)`` over the image, per
  channel: the other render's variance map, rescaled to this render's total. Under the
  null the two maps have the same shape up to one factor (the budgets' ratio times the
  estimators' per-sample efficiency), and an image-wide total is unbiased and barely
  noisy, unlike one pixel's variance; no sample count is needed. ``cross="n"`` uses
  ``rho = nb / na`` (the same per-sample variance on both sides), ``"none"`` turns the
  floor off. A side with ``n = inf`` (a closed form, whose variance is its uncertainty)
  or without any variance gets no cross floor. In a pixel the other render knows
  better, the floor restores the variance this render missed; elsewhere it costs a
  little power (the max of two estimates). Tiles floor their variance sums the same way.
* ``local`` (the neighbourhood): each pixel's variance is raised to the mean variance
  of its ``(2r+1)^2`` neighbourhood in the same render (``r = local``, default 2, 0
  off): rare paths cover several pixels, so a pixel that missed one sees its
  neighbours' spikes. It matters where the estimators differ (a brute-force path
  tracer against one with next-event estimation), which the cross floor cannot see.

Wherever a floor replaces a variance its degrees of freedom go with it (the other
render's ``n - 1``; Satterthwaite's pooled value for a neighbourhood), so a floor does
not also inherit the heavy t tails of a single pixel's estimate.

Assumptions: pixels are independent (each sample lands in one pixel: rtref's box pixel
filter; a Mitsuba reference must use ``rfilter`` ``box``, since a wider filter
correlates neighbours and the tile variances, sums of pixel variances, would then be
too small), and the samples behind one mean are independent.

Measured (``tests/test_validation_stats.py``): for a 16-spp against a 4096-spp render of
heavy-tailed synthetic pixels the naive Welch test says ``different`` for 200 of 200
seed pairs at alpha = 0.01, the floored test for none; on path-traced renders of
``scenes/glass-under-area-light.xml`` (16 against 1024 spp) 20 of 20 against 0 of 20.

Where both renders' own variances are zero (every sample of both gave the same value: a
directly seen emitter, the background, a deterministic Whitted render with one ray
through each pixel centre) both claim certainty, and the floors do not apply there; but
a float32 film cannot resolve a variance below the rounding of its ``sum x^2`` (and
loses all of it for values below 1e-19), so every variance is first raised to that
resolution (:func:`_resolution`): equal means give p = 1, means that differ by more
than a few float32 rounding steps a tiny p (a real difference). Only ``n = inf`` sides
(closed forms) can be exact: a zero difference variance there gives p = 1 for means
equal within 4 float32 ulps, else p = 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy import stats as sps

__all__ = ["Comparison", "Estimate", "compare", "tile_sizes", "welch"]

# Means that differ by at most this many float32 ulps count as equal where both
# variances are zero: EXR stores float32, and two exact renders may round differently.
_EXACT_ULPS = 4.0
_F32_EPS = float(np.finfo(np.float32).eps)
_F32_TINY = float(np.finfo(np.float32).tiny)  # squares below it flush to zero


@dataclass
class Estimate:
    """One render's pixel means and the variance of each mean.

    Parameters
    ----------
    mean : numpy.ndarray
        ``(H, W, 3)`` pixel means (linear radiance).
    var : numpy.ndarray
        ``(H, W, 3)`` variance of each *mean* (the sample variance over ``n``), as
        ``rtref render --variance`` writes it.
    n : int or float
        Independent samples behind each mean (spp, or the number of renders averaged);
        sets the Welch degrees of freedom and the per-sample variance ``n * var``.
        ``math.inf`` means "many": the t tests become z tests.
    """

    mean: np.ndarray
    var: np.ndarray
    n: float

    def __post_init__(self) -> None:
        self.mean = np.asarray(self.mean, dtype=np.float64)
        self.var = np.asarray(self.var, dtype=np.float64)
        if self.mean.ndim == 2:
            self.mean = np.repeat(self.mean[..., None], 3, axis=-1)
        if self.var.ndim == 2:
            self.var = np.repeat(self.var[..., None], 3, axis=-1)
        if self.mean.ndim != 3 or self.mean.shape[-1] != 3:
            raise ValueError(f"Estimate: mean must have shape (H, W, 3), got {self.mean.shape}")
        if self.var.shape != self.mean.shape:
            raise ValueError(f"Estimate: variance shape {self.var.shape} differs from the "
                             f"mean's {self.mean.shape}")
        if not (np.all(np.isfinite(self.mean)) and np.all(np.isfinite(self.var))):
            raise ValueError("Estimate: mean and variance must be finite (found NaN or inf)")
        if np.any(self.var < 0):
            raise ValueError(f"Estimate: negative variance (min {self.var.min():g})")
        if not self.n >= 2:
            raise ValueError(f"Estimate: n must be >= 2 samples for a variance, got {self.n}")

    @classmethod
    def from_renders(cls, images: Sequence[np.ndarray]) -> Estimate:
        """The mean of independent renders and the variance of that mean.

        ``var = s^2 / N`` with ``s^2`` the unbiased sample variance over the ``N``
        renders; ``n = N``.
        """
        stack = np.stack([np.asarray(im, dtype=np.float64) for im in images])
        if len(stack) < 2:
            raise ValueError("Estimate.from_renders: need at least 2 independent renders, "
                             f"got {len(stack)}")
        return cls(stack.mean(axis=0), stack.var(axis=0, ddof=1) / len(stack), len(stack))

    @property
    def shape(self) -> tuple[int, int]:
        return self.mean.shape[:2]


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
        }


# ---- The Welch test ----


def welch(d: np.ndarray, va: np.ndarray, vb: np.ndarray, dof_a: float, dof_b: float,
          exact_tol: np.ndarray | float = 0.0,
          exact: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided Welch t test of a difference of means; returns ``(p, z)``.

    Parameters
    ----------
    d : numpy.ndarray
        Differences of the means, ``a - b``.
    va, vb : numpy.ndarray
        Variances of the two means (not of one sample).
    dof_a, dof_b : float or numpy.ndarray
        Degrees of freedom of each variance estimate (``n - 1`` for a sample variance).
    exact_tol : float or numpy.ndarray
        Where the difference is exact: ``|d| <= exact_tol`` gives p = 1, else p = 0.
    exact : numpy.ndarray, optional
        Where the difference is exact (both renders' samples all identical); default
        ``va + vb == 0``.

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
    differs = exact & (np.abs(d) > exact_tol)
    p = np.where(exact, np.where(differs, 0.0, 1.0), p)
    z = np.where(exact, np.where(differs, np.copysign(np.inf, d), 0.0), z)
    return p, z


def sidak(p_min: np.ndarray | float, m: int) -> np.ndarray | float:
    """Sidak's family p-value of the smallest of ``m`` p-values: ``1 - (1 - p)^m``."""
    with np.errstate(divide="ignore"):
        return -np.expm1(m * np.log1p(-np.minimum(p_min, 1.0)))


def _resolution(e: Estimate) -> np.ndarray:
    """The smallest variance of the mean a float32 film resolves, per pixel and channel.

    A film that accumulates ``sum x`` and ``sum x^2`` in float32 (rtref's, Mitsuba's)
    and returns ``(sum x^2 / n - mean^2) / (n - 1)`` loses every variance below the
    rounding of ``sum x^2``: about ``eps32 sqrt(n) E[x^2]`` for a float32 sum of ``n``
    terms, and everything where ``x^2`` underflows (``|x| < 1e-19``). A variance of 0 is
    then "below resolution", not "exact": it is raised to
    ``(eps32 sqrt(n) (mean^2 + n var) + tiny32) / (n - 1)`` (relative standard deviation
    about ``3.5e-4 n^(1/4) / sqrt(n - 1)``). Zero for ``n = inf`` (closed forms).
    """
    if math.isinf(e.n):
        return np.zeros_like(e.var)
    second = e.mean * e.mean + e.n * e.var  # E[x^2] of one sample
    return (_F32_EPS * math.sqrt(e.n) * second + _F32_TINY) / (e.n - 1)


def _cross_ratio(test: Estimate, ref: Estimate, mode: str) -> np.ndarray | None:
    """The factor ``rho`` (per channel) with ``va ~ rho * vb`` under the null, or None.

    ``"n"``: ``rho = nb / na`` (both renders' samples have the same variance).
    ``"scaled"``: ``rho = sum(va) / sum(vb)`` over the image (the variance maps have the
    same shape up to one factor: the budgets' ratio times the estimators' efficiency
    ratio; image-wide sums are unbiased and barely noisy, unlike one pixel's variance).
    None (no floor) for ``"none"``, and where a side has ``n = inf`` (a closed form or
    an exact value: its variance is an uncertainty, not a Monte Carlo estimate of the
    same shape) or no variance at all.
    """
    if mode == "none" or math.isinf(test.n) or math.isinf(ref.n):
        return None
    sa, sb = test.var.sum(axis=(0, 1)), ref.var.sum(axis=(0, 1))
    if np.any(sa <= 0) or np.any(sb <= 0):
        return None
    return np.full(3, ref.n / test.n) if mode == "n" else sa / sb


def _raise(v: np.ndarray, dof: np.ndarray, floor: np.ndarray,
           floor_dof: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``max(v, floor)``, with the degrees of freedom of whichever estimate is kept."""
    up = floor > v
    return np.where(up, floor, v), np.where(up, floor_dof, dof)


def _cross_floor(va, dof_a, vb, dof_b, rho: np.ndarray | None):
    """``va >= rho * vb`` and ``vb >= va / rho``: each side floored by the other."""
    if rho is None:
        return va, dof_a, vb, dof_b
    va2, dof_a2 = _raise(va, dof_a, vb * rho, dof_b)
    vb2, dof_b2 = _raise(vb, dof_b, va / rho, dof_a)
    return va2, dof_a2, vb2, dof_b2


def _local_floor(v: np.ndarray, dof: float, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """``v`` raised to its mean over the ``(2 r + 1)^2`` neighbourhood of each pixel.

    The neighbourhood mean pools many variance estimates, so where it is kept its
    degrees of freedom are Satterthwaite's ``(sum v)^2 / sum(v^2 / dof)`` (about
    ``(2 r + 1)^2 dof`` where the variance is even), not the pixel's own ``dof``.
    Windows are cut at the image border (no pixel counted twice).
    """
    own_dof = np.full(v.shape, float(dof))
    if radius <= 0:
        return v, own_dof
    size = (2 * radius + 1, 2 * radius + 1, 1)

    def window_sum(x: np.ndarray) -> np.ndarray:
        return ndimage.uniform_filter(x, size=size, mode="constant") * np.prod(size)

    count = window_sum(np.ones(v.shape[:2] + (1,)))
    total = window_sum(v)
    with np.errstate(divide="ignore", invalid="ignore"):
        spread = window_sum(v * v) / dof
        pooled_dof = np.where(spread > 0, total * total / np.where(spread > 0, spread, 1),
                              np.inf)
    return _raise(v, own_dof, np.maximum(total, 0.0) / count, pooled_dof)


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


def _tile_test(d, va, vb, tol, test: Estimate, ref: Estimate, k: int,
               rho: np.ndarray | None):
    """Welch test of each tile's mean difference; ``(p, z)`` of shape (H/k, W/k, 3).

    The variances are the tiles' sums of the pixels' own ones; the cross floor applies
    to those sums (a tile's total is known far better than one pixel's, so the floor
    costs little power there, yet it still catches a tile whose rare paths one render
    missed altogether).
    """
    dof_a, dof_b = test.n - 1, ref.n - 1
    ones = np.ones(d.shape[:2] + (1,))
    count = _tile_sum(ones, k)
    D = _tile_sum(d, k) / count
    Va, Vb = _tile_sum(va, k) / count**2, _tile_sum(vb, k) / count**2
    # Welch-Satterthwaite for a sum of independent variance estimates, per side.
    with np.errstate(divide="ignore", invalid="ignore"):
        fa = _tile_sum(va * va / dof_a, k) / count**4
        fb = _tile_sum(vb * vb / dof_b, k) / count**4
        dof_ta = np.where(fa > 0, Va * Va / np.where(fa > 0, fa, 1), np.inf)
        dof_tb = np.where(fb > 0, Vb * Vb / np.where(fb > 0, fb, 1), np.inf)
    Va, dof_ta, Vb, dof_tb = _cross_floor(Va, dof_ta, Vb, dof_tb, rho)
    return welch(D, Va, Vb, dof_ta, dof_tb, _tile_sum(tol, k) / count)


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
    tol = _EXACT_ULPS * _F32_EPS * np.maximum(np.abs(test.mean), np.abs(ref.mean))

    # Per pixel and channel, then Sidak over the 3 channels for the (H, W) map.
    res_a, res_b = _resolution(test), _resolution(ref)
    va0, vb0 = np.maximum(test.var, res_a), np.maximum(ref.var, res_b)
    va, dof_a = _local_floor(va0, test.n - 1, local)
    vb, dof_b = _local_floor(vb0, ref.n - 1, local)
    rho = _cross_ratio(test, ref, cross)
    va, dof_a, vb, dof_b = _cross_floor(va, dof_a, vb, dof_b, rho)
    # Where every sample of both renders was the same, both claim certainty: only the
    # float32 resolution applies, no floor from noisier neighbours (module docstring).
    certain = (test.var <= 0) & (ref.var <= 0)
    va, vb = np.where(certain, res_a, va), np.where(certain, res_b, vb)
    dof_a = np.where(certain, test.n - 1, dof_a)
    dof_b = np.where(certain, ref.n - 1, dof_b)
    p3, z3 = welch(d, va, vb, dof_a, dof_b, tol)
    pixel_p = sidak(p3.min(axis=-1), 3)
    pick = np.argmax(np.abs(z3), axis=-1)[..., None]
    z = np.take_along_axis(z3, pick, axis=-1)[..., 0]
    family_p = {"pixels": float(sidak(p3.min(), p3.size))}

    # Tiles of every size; the smallest ones give the block map.
    block_p = None
    for k in tile_sizes(test.shape, block):
        pt, _ = _tile_test(d, va0, vb0, tol, test, ref, k, rho)
        if block_p is None:
            block_p = sidak(pt.min(axis=-1), 3)
        family_p[f"tiles {k}"] = float(sidak(pt.min(), pt.size))

    # Bonferroni across the families.
    p_value = min(1.0, len(family_p) * min(family_p.values()))
    floors = [f for f, on in ((f"cross ({cross})", cross != "none"),
                                     (f"local r={local}", local > 0)) if on]
    sizes = ", ".join(str(k) for k in tile_sizes(test.shape, block))
    name = (f"Welch t per pixel and channel and on tile means ({sizes} px); variance "
            f"floors: {', '.join(floors) or 'none'}; Sidak within each of "
            f"{len(family_p)} families, Bonferroni across them")
    result = Comparison(
        verdict="different" if p_value <= alpha else "same", p_value=p_value,
        alpha=alpha, test=name, pixel_p=pixel_p, z=z, block_p=block_p,
        family_p=family_p, channel_p=p3, channel_z=z3)
    if metrics:
        from rtref.validation import metrics as m

        result.metrics = m.all_metrics(test.mean, ref.mean)
    return result
