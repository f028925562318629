"""Descriptive error numbers and maps beside the verdict: relMSE, SMAPE, FLIP, CIEDE2000.

None of these is a test: they say *how far* two images are apart, in the units the
rendering literature reports, while :mod:`rtref.validation.stats` says whether the
difference is more than noise. Every function takes numpy ``(H, W, 3)`` linear RGB
images (anything ``numpy.asarray`` converts), ``test`` first and the reference second.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from rtref.io.srgb import srgb_encode

__all__ = ["MAPE_EPS", "RELMSE_EPS", "SMAPE_EPS", "TRIM", "all_metrics", "ciede2000",
           "error_map", "flip", "flip_map", "mape", "pixel_errors", "relmse", "smape",
           "tonemap", "trimmed_mean", "z_map_image"]

# relMSE's denominator offset: the value of Rousselle et al. 2011 ("Adaptive sampling and
# reconstruction using greedy error minimization") and Mitsuba/pbrt benchmarks; it keeps
# black reference pixels from dominating the mean.
RELMSE_EPS = 1e-2
# SMAPE's offset, as in Vogels et al. 2018 ("Denoising with kernel prediction and
# asymmetric loss functions"): |a - b| / (|a| + |b| + eps), between 0 and 1.
SMAPE_EPS = 1e-2
# MAPE's offset: |a - b| / (|b| + eps), the relative error of each value, kept finite over
# black reference pixels (the offset of relMSE's denominator, as in the path-guiding
# comparisons of Mueller et al. that report both).
MAPE_EPS = 1e-2
# The share of pixels a trimmed relMSE drops, the largest errors first (fireflies): 0.1 %.
TRIM = 1e-3


def _pair(test: npt.ArrayLike, ref: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.asarray(test, dtype=np.float64), np.asarray(ref, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"metrics: image shapes differ: test {a.shape}, ref {b.shape}")
    return a, b


def relmse(test: npt.ArrayLike, ref: npt.ArrayLike, eps: float = RELMSE_EPS) -> float:
    """Relative mean squared error: the mean over pixels and channels of
    ``(test - ref)^2 / (ref^2 + eps)``, ``eps = 1e-2``."""
    a, b = _pair(test, ref)
    return float(np.mean((a - b) ** 2 / (b * b + eps)))


def smape(test: npt.ArrayLike, ref: npt.ArrayLike, eps: float = SMAPE_EPS) -> float:
    """Symmetric mean absolute percentage error: the mean of
    ``|test - ref| / (|test| + |ref| + eps)``, ``eps = 1e-2`` (0 equal, 1 at most)."""
    a, b = _pair(test, ref)
    return float(np.mean(np.abs(a - b) / (np.abs(a) + np.abs(b) + eps)))


def mape(test: npt.ArrayLike, ref: npt.ArrayLike, eps: float = MAPE_EPS) -> float:
    """Mean absolute percentage error: the mean of ``|test - ref| / (|ref| + eps)``."""
    a, b = _pair(test, ref)
    return float(np.mean(np.abs(a - b) / (np.abs(b) + eps)))


def pixel_errors(test: npt.ArrayLike, ref: npt.ArrayLike) -> dict[str, np.ndarray]:
    """Per-pixel error terms ``(H, W)`` whose means are the image's errors: ``relmse``
    and ``mape`` (channel means of the terms of :func:`relmse` and :func:`mape`) and
    ``flip`` (FLIP's error map, :func:`flip_map`). A mean's standard error over the
    pixels is then ``std / sqrt(pixels)``; the trimmed relMSE is the mean of the
    ``relmse`` terms without the largest :data:`TRIM` of them."""
    a, b = _pair(test, ref)
    return {"relmse": np.mean((a - b) ** 2 / (b * b + RELMSE_EPS), axis=-1),
            "mape": np.mean(np.abs(a - b) / (np.abs(b) + MAPE_EPS), axis=-1),
            "flip": flip_map(a, b)}


def trimmed_mean(terms: np.ndarray, trim: float = TRIM) -> tuple[float, float]:
    """The mean of ``terms`` without its largest ``trim`` share (at least one value is
    dropped once there are 1/trim or more; none below), and its standard error."""
    x = np.sort(np.ravel(terms))
    keep = x[:len(x) - int(np.floor(trim * len(x)))]
    return float(np.mean(keep)), float(np.std(keep) / np.sqrt(max(len(keep), 1)))


def tonemap(image: npt.ArrayLike, exposure: float = 0.0) -> np.ndarray:
    """The display image: ``srgb_encode(clip(2^exposure * L, 0, 1))`` (as PNG output)."""
    x = np.asarray(image, dtype=np.float64) * 2.0**exposure
    return srgb_encode(np.clip(x, 0.0, 1.0))


def flip(test: npt.ArrayLike, ref: npt.ArrayLike, exposure: float = 0.0) -> float:
    """Mean LDR-FLIP error (Andersson et al. 2020) of the tone-mapped images.

    Both images are tone-mapped as rtref writes PNGs (:func:`tonemap`) and given to
    NVIDIA's ``flip_evaluator.evaluate(ref, test, "LDR")`` at its default 67 pixels per
    degree. 0 is identical, 1 the largest error.
    """
    return float(np.mean(flip_map(test, ref, exposure)))


def flip_map(test: npt.ArrayLike, ref: npt.ArrayLike, exposure: float = 0.0) -> np.ndarray:
    """LDR-FLIP's per-pixel error map ``(H, W)`` in [0, 1] (:func:`flip`: its mean)."""
    import flip_evaluator

    a, b = _pair(test, ref)
    err, _, _ = flip_evaluator.evaluate(
        np.ascontiguousarray(tonemap(b, exposure), dtype=np.float32),
        np.ascontiguousarray(tonemap(a, exposure), dtype=np.float32),
        "LDR", inputsRGB=True, applyMagma=False, computeMeanError=False)
    return np.asarray(err, dtype=np.float64).reshape(a.shape[:2])


def ciede2000(test: npt.ArrayLike, ref: npt.ArrayLike, exposure: float = 0.0) -> float:
    """Mean CIEDE2000 colour difference of the displayed colours (colour-science).

    Linear sRGB after exposure and clipping to [0, 1] (what a display shows) goes to
    CIE XYZ and L*a*b* under D65; ``delta E 2000`` (Sharma et al. 2005) is averaged
    over pixels. About 1 is a just-noticeable difference.
    """
    import colour

    a, b = _pair(test, ref)
    d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]

    def lab(x: np.ndarray) -> np.ndarray:
        rgb = np.clip(x * 2.0**exposure, 0.0, 1.0)
        xyz = colour.RGB_to_XYZ(rgb, colour.RGB_COLOURSPACES["sRGB"])
        return colour.XYZ_to_Lab(xyz, d65)

    return float(np.mean(colour.delta_E(lab(a), lab(b), method="CIE 2000")))


def all_metrics(test: npt.ArrayLike, ref: npt.ArrayLike) -> dict[str, float]:
    """``relmse``, ``smape``, ``flip`` and ``ciede2000`` of ``test`` against ``ref``."""
    return {"relmse": relmse(test, ref), "smape": smape(test, ref),
            "flip": flip(test, ref), "ciede2000": ciede2000(test, ref)}


def error_map(test: npt.ArrayLike, ref: npt.ArrayLike, eps: float = RELMSE_EPS) -> np.ndarray:
    """Per-pixel relative squared error ``(test - ref)^2 / (ref^2 + eps)``, (H, W, 3)."""
    a, b = _pair(test, ref)
    return (a - b) ** 2 / (b * b + eps)


def z_map_image(z: npt.ArrayLike, z_max: float = 5.0) -> np.ndarray:
    """A signed z map as a display image: black where the renders agree, red where the
    test is brighter, blue where it is darker, saturating at ``|z| = z_max``.

    Parameters
    ----------
    z : array_like
        ``(H, W)`` signed z-scores (``Comparison.z``).
    z_max : float
        The |z| shown at full intensity.

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` float32 image with values in [0, 1] (linear; write as PNG or EXR).
    """
    z = np.nan_to_num(np.asarray(z, dtype=np.float64), posinf=z_max, neginf=-z_max)
    s = np.clip(z / z_max, -1.0, 1.0)
    out = np.zeros(z.shape + (3,), dtype=np.float32)
    out[..., 0] = np.maximum(s, 0.0)
    out[..., 2] = np.maximum(-s, 0.0)
    # A little green for the very significant, so |z| >= z_max stands out as pink/cyan.
    out[..., 1] = 0.5 * (np.abs(z) >= z_max)
    return out
