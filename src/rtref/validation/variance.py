"""Lower bounds on a render's variance estimates: the trap of rare paths, and its fix.

Every function takes :class:`rtref.validation.stats.Estimate`-like objects (``mean``,
``var``, ``n``) or their arrays; :func:`rtref.validation.stats.compare` applies them.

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
  The totals are plain sums on purpose: a render's rare-path variance can sit in a few
  pixels (a caustic), and clipping the largest ones (tried: winsorizing at the 99.5th
  percentile) let 16-spp caustic renders fail again. The price: one firefly holding
  most of a render's variance inflates the other's floor everywhere (power, not false
  alarms, is lost); ``cross="n"`` is immune to that when both renders use the same
  estimator.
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

Measured (``tests/test_validation_stats.py``; rtref's path tracer at 64 x 48 with
``python -m rtref.validation.rejection SCENE --spp 16 --ref-spp 512``): for a 16-spp
against a 4096-spp render of heavy-tailed synthetic pixels the naive Welch test says
``different`` for 200 of 200 seed pairs at alpha = 0.01, the floored test for none; on
``glass-under-area-light`` (16 against 1024 spp, 128 x 96) 20 of 20 against 0 of 20; on
``cornell-diffuse`` and ``10-photon-caustic`` (16 against 512 spp) 20 of 20 against 0.

Where both renders' own variances are zero (every sample of both gave the same value: a
directly seen emitter, the background, a deterministic Whitted render with one ray
through each pixel centre) both claim certainty, and the floors do not apply there; but
a float32 film cannot resolve a variance below the rounding of its ``sum x^2`` (and
loses all of it for values below 1e-19), so every variance is first raised to that
resolution (:func:`resolution`). Two renders of the same constant still differ by their
float32 rounding, which every replica shares and which averaging does not shrink: that
is each estimate's ``bound`` (:mod:`rtref.validation.stats`), used up by the difference
before these variances are asked to explain the rest. A zero variance is trusted only
where both sides have finitely many renders; against a closed form (``n = inf``) the
render keeps its neighbourhood floor (its samples may all have missed the same thing).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

__all__ = ["cross_floor", "cross_ratio", "local_floor", "resolution"]

_F32_EPS = float(np.finfo(np.float32).eps)
_F32_TINY = float(np.finfo(np.float32).tiny)  # the smallest normal float32


def resolution(e) -> np.ndarray:
    """The smallest variance of the mean a float32 film resolves, per pixel and channel.

    ``e.resolution`` where the estimate gives one; else this, for a film that
    accumulates ``sum x`` and ``sum x^2`` in float32 (rtref's ``film.py``) and returns
    ``(sum x^2 / n - mean^2) / (n - 1)``: it loses every variance below the rounding of
    ``sum x^2``, about ``eps32 sqrt(n) E[x^2]`` for a float32 sum of ``n`` terms. The
    variance of the mean is itself a float32: below the smallest normal number
    ``tiny32`` (1.2e-38) it keeps few bits, below 1.4e-45 it is 0. That happens in the
    far tail of a glossy lobe, a channel 1e-18 of a pixel's light, where the variance of
    the mean is ~1e-44: two renders of the same scene then differ by many "standard
    deviations" of 0. A variance of 0 is "below resolution", not "exact": it is raised
    to ``eps32 sqrt(n) (mean^2 + n var) / (n - 1) + tiny32`` (relative standard deviation
    about ``3.5e-4 n^(1/4) / sqrt(n - 1)``; a standard deviation of at least 1.1e-19).
    Zero for ``n = inf`` (closed forms).
    """
    if getattr(e, "resolution", None) is not None:
        return np.asarray(e.resolution, dtype=np.float64)
    if math.isinf(e.n):
        return np.zeros_like(e.var)
    second = e.mean * e.mean + e.n * e.var  # E[x^2] of one sample
    return _F32_EPS * math.sqrt(e.n) * second / (e.n - 1) + _F32_TINY


def cross_ratio(test, ref, mode: str) -> np.ndarray | None:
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


def cross_floor(va, dof_a, vb, dof_b, rho: np.ndarray | None):
    """``va >= rho * vb`` and ``vb >= va / rho``: each side floored by the other."""
    if rho is None:
        return va, dof_a, vb, dof_b
    va2, dof_a2 = _raise(va, dof_a, vb * rho, dof_b)
    vb2, dof_b2 = _raise(vb, dof_b, va / rho, dof_a)
    return va2, dof_a2, vb2, dof_b2


def local_floor(v: np.ndarray, dof: float, radius: int) -> tuple[np.ndarray, np.ndarray]:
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
