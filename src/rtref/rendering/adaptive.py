"""Adaptive antialiasing (the report's chapter 9): rays through pixel corners, and
quadrants subdivided where their corners disagree.

Level 0 traces one ray through every pixel corner (a (W+1) x (H+1) grid, shared by
neighbouring pixels). A square whose four corner radiances differ from their mean by
more than ``aa_threshold`` (in any channel, after clamping to the displayable [0, 1])
is split into four: five new rays, through its edge midpoints and centre. Up to
``aa_depth`` levels. A square's value is the mean of its corners, or of its four
quadrants' values where it was split; a pixel's value is its square's.

The bookkeeping (which squares split) is small and lives in NumPy; each level's rays
are traced as one Dr.Jit wavefront. The Whitted integrator is deterministic, so one
round suffices; a stochastic integrator averages ``spp`` independent rounds.
"""

from __future__ import annotations

import numpy as np

from rtref.core.backend import NUMPY_FLOAT, Bool, TensorXf
from rtref.rendering.driver import CameraSamples, Timing, timed
from rtref.rendering.film import FilmResult


def trace_points(dev, radiance, samples: CameraSamples, film: np.ndarray,
                 first_pass: int) -> np.ndarray:
    """Radiance (n, 3) of camera rays through film positions ``film`` (n, 2), in pixels."""
    out = np.empty((len(film), 3), NUMPY_FLOAT)
    for where, ray, rng in samples.listed(film, first_pass):
        L = radiance(dev, ray, rng, Bool(True))
        out[where] = np.stack([np.asarray(L[c]) for c in range(3)], axis=1)
    return out


def _split(corners: np.ndarray, threshold: float) -> np.ndarray:
    c = np.clip(corners, 0.0, 1.0)
    return (np.abs(c - c.mean(axis=1, keepdims=True)) > threshold).any(axis=(1, 2))


def adaptive_round(dev, radiance, samples: CameraSamples, threshold: float, depth: int,
                   round_index: int) -> tuple[np.ndarray, int]:
    """One adaptive estimate of the image (H, W, 3) and the number of rays it traced."""
    W, H = samples.camera.width, samples.camera.height
    gy, gx = np.mgrid[0:H + 1, 0:W + 1]
    grid = np.stack([gx.ravel(), gy.ravel()], axis=1).astype(np.float64)
    passes = round_index * 1000
    Lg = trace_points(dev, radiance, samples, grid, passes).reshape(H + 1, W + 1, 3)
    rays = len(grid)
    # Squares: origin (x0, y0), size s; corners ordered (00, 10, 01, 11).
    py, px = np.mgrid[0:H, 0:W]
    origin = np.stack([px.ravel(), py.ravel()], axis=1).astype(np.float64)
    corners = np.stack([Lg[:-1, :-1], Lg[:-1, 1:], Lg[1:, :-1], Lg[1:, 1:]], axis=2)
    corners = corners.reshape(-1, 4, 3)
    size = 1.0
    levels = []  # per level: (split mask, corners)
    for level in range(depth + 1):
        split = _split(corners, threshold) if level < depth else np.zeros(len(corners), bool)
        levels.append((split, corners))
        if not split.any():
            break
        o, c = origin[split], corners[split]
        h = size / 2
        # New points: bottom-mid, left-mid, centre, right-mid, top-mid (film y grows down).
        offs = np.array([[h, 0], [0, h], [h, h], [2 * h, h], [h, 2 * h]])
        pts = (o[:, None, :] + offs[None]).reshape(-1, 2)
        Ln = trace_points(dev, radiance, samples, pts, passes + level + 1).reshape(-1, 5, 3)
        rays += len(pts)
        c00, c10, c01, c11 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        m0, ml, mc, mr, m1 = (Ln[:, i] for i in range(5))
        # Children in order (top-left, top-right, bottom-left, bottom-right).
        corners = np.stack([
            np.stack([c00, m0, ml, mc], 1), np.stack([m0, c10, mc, mr], 1),
            np.stack([ml, mc, c01, m1], 1), np.stack([mc, mr, m1, c11], 1)], axis=1)
        corners = corners.reshape(-1, 4, 3)
        origin = (o[:, None, :] + np.array([[0, 0], [h, 0], [0, h], [h, h]])[None]).reshape(-1, 2)
        size = h
    # ---- Values, from the finest level up ----
    value = None
    for split, c in reversed(levels):
        v = c.mean(axis=1)
        if value is not None:
            v[split] = value.reshape(-1, 4, 3).mean(axis=1)
        value = v
    return value.reshape(H, W, 3), rays


def render_adaptive(dev, radiance, opts, progress=None, deterministic: bool = True) -> FilmResult:
    rounds = 1 if deterministic else opts.spp
    samples = CameraSamples.of(dev, opts)
    timing = Timing()
    images = []
    with timed(timing):
        for r in range(rounds):
            img, rays = adaptive_round(dev, radiance, samples, opts.aa_threshold,
                                       opts.aa_depth, r)
            images.append(img)
            timing.samples += rays
            if progress is not None:
                progress(opts.spp if deterministic else 1)
    stack = np.stack(images)
    mean = stack.mean(axis=0)
    var = stack.var(axis=0, ddof=1) / rounds if rounds > 1 else np.zeros_like(mean)
    return FilmResult(TensorXf(mean), TensorXf(var.astype(NUMPY_FLOAT)), rounds, timing)


__all__ = ["adaptive_round", "render_adaptive", "trace_points"]
