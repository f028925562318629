"""A render as data: per-pixel means, the variance of each mean, and a bound on its
systematic error (:class:`Estimate`), as :func:`rtref.validation.stats.compare` tests
them.

Bounded errors are not noise
----------------------------
Each :class:`Estimate` also carries a ``bound``: an error its mean may have
*systematically*, the same in every replica and neighbouring pixel, which averaging
over renders or tiles does not shrink. Float32 rounding is one (the default,
:func:`rounding_bound`): a film's float32 sum of ``n`` samples is off by at most
``(n - 1) u sum |x|`` (Higham 2002, 4.2; ``u = 2^-24``), and over a constant
background every replica rounds the same way. Measured there, Mitsuba 3
(``llvm_ad_rgb``, box filter) is off the float32 colour by up to 2.8, 49 and 232 ``u``
at 16, 256 and 1024 spp, rtref's film by 1.2, 7.3 and 28 ``u``: within ``(n + 4) u``.
A closed form's quadrature error and a documented approximation (an allowance) are
declared bounds (:func:`rtref.validation.references.reference_estimate`).

A difference within the bounds is no evidence: every test first shrinks it toward 0,
``d' = sign(d) max(|d| - B, 0)`` with ``B = bound_test + bound_ref``, a tile's ``B``
being the mean of its pixels' (``|mean e| <= mean |e|``: not divided by
``sqrt(pixels)``). Under the null with ``|bias| <= B``, ``P(|d'| > c) <= P(|noise| >
c)``: the level stays alpha. A rounding bound is 1e-6 .. 1e-4 of the value, so it
cannot hide a missed rare path (a difference of the order of the value itself).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["ASSUMED_SAMPLES", "ROUNDING_STEPS", "Estimate", "rounding_bound"]

_F32_U = 2.0**-24  # float32 unit roundoff: one rounding moves x by at most u |x|
# Roundings of a render's value besides its sum: the division by n, a weight or colour
# conversion, the EXR's float32 (two renders of one closed form may differ by 4 of them).
ROUNDING_STEPS = 4
# Float32 terms behind each render of Estimate.from_renders when the caller does not
# say: the suites' largest per-render budget (Mitsuba's full references, 1024 spp).
ASSUMED_SAMPLES = 1024


def rounding_bound(mean: np.ndarray, samples: float) -> np.ndarray:
    """The float32 rounding error a render's mean may have: ``(samples + 4) u |mean|``.

    Parameters
    ----------
    mean : numpy.ndarray
        Pixel means (for several renders: the mean of their absolute values).
    samples : float
        Terms each render summed in float32 (its spp; 0 for a value computed directly).

    Returns
    -------
    numpy.ndarray
        Higham's ``(n - 1) u sum |x|`` for a float32 sum of ``n`` non-negative terms,
        relative to their mean, plus :data:`ROUNDING_STEPS` roundings (module docstring).
    """
    return (samples + ROUNDING_STEPS) * _F32_U * np.abs(mean)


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
    dof : float, optional
        Degrees of freedom of ``var`` where they are not ``n - 1`` (a stratified
        film's pair estimate has one per pair, :mod:`rtref.rendering.film`).
    resolution : numpy.ndarray or float, optional
        The smallest variance of the mean the data resolve (a variance below it may
        be anything up to it). Default: that of a float32 film's one-pass variance
        (:func:`rtref.validation.variance.resolution`), which is what ``rtref render``
        writes; :meth:`from_renders` sets the float32 rounding of the renders instead.
        Give 0 only for variances known exactly (then a zero variance is certainty).
    bound : numpy.ndarray or float, optional
        A bound on the mean's systematic error, absolute, per pixel and channel:
        ``|mean - the value it estimates| <= bound`` beyond the noise ``var`` describes
        (module docstring). Default: the float32 rounding of a film of ``n`` samples,
        ``rounding_bound(mean, n)`` (``n = inf``: of a value computed directly,
        ``rounding_bound(mean, 0)``). Give 0 for float64 data.
    """

    mean: np.ndarray
    var: np.ndarray
    n: float
    resolution: np.ndarray | float | None = None
    bound: np.ndarray | float | None = None
    dof: float | None = None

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
        if self.dof is None:
            self.dof = self.n - 1
        elif not self.dof >= 1:
            raise ValueError(f"Estimate: dof must be >= 1, got {self.dof}")
        if self.resolution is not None:
            self.resolution = np.broadcast_to(
                np.asarray(self.resolution, dtype=np.float64), self.mean.shape)
            if np.any(~np.isfinite(self.resolution)) or np.any(self.resolution < 0):
                raise ValueError("Estimate: resolution must be finite and >= 0")
        if self.bound is None:
            self.bound = rounding_bound(self.mean, 0.0 if math.isinf(self.n) else self.n)
        self.bound = np.broadcast_to(np.asarray(self.bound, dtype=np.float64),
                                     self.mean.shape)
        if np.any(~np.isfinite(self.bound)) or np.any(self.bound < 0):
            raise ValueError("Estimate: bound must be finite and >= 0")

    @classmethod
    def from_renders(cls, images: Sequence[np.ndarray],
                     samples: float | None = None) -> Estimate:
        """The mean of independent renders and the variance of that mean.

        ``var = s^2 / N`` with ``s^2`` the unbiased sample variance over the ``N``
        renders (computed in float64); ``n = N``; ``resolution`` the variance of the
        mean that the renders' float32 rounding hides, ``(eps32 mean)^2 / N``;
        ``bound`` the rounding every render shares (it does not average out over
        ``N``), :func:`rounding_bound` of the mean ``|x|`` for ``samples`` float32 terms
        per render (default :data:`ASSUMED_SAMPLES`).
        """
        stack = np.stack([np.asarray(im, dtype=np.float64) for im in images])
        if len(stack) < 2:
            raise ValueError("Estimate.from_renders: need at least 2 independent renders, "
                             f"got {len(stack)}")
        mean, N = stack.mean(axis=0), len(stack)
        rounding = (float(np.finfo(np.float32).eps) * mean) ** 2 / N
        samples = ASSUMED_SAMPLES if samples is None else samples
        bound = rounding_bound(np.abs(stack).mean(axis=0), samples)
        return cls(mean, stack.var(axis=0, ddof=1) / N, N, rounding, bound)

    @property
    def shape(self) -> tuple[int, int]:
        return self.mean.shape[:2]
