"""The film: camera samples accumulated in passes into per-pixel mean and variance.

A pass traces ``k`` samples of every pixel (:mod:`rtref.rendering.driver` decides which
rays, with which random numbers), one lane per pixel looping over its samples, so memory
is bounded by the resolution for any sample count, and every full pass runs the same
compiled kernel. Later passes replay the kernels the first one recorded, without
tracing the integrator again (``dr.freeze``, :func:`_pass_step`): tracing was most of
a small render's time (``benchmarks/frozen_passes.py``).

The variance of a pixel's mean. Where the camera rays are stratified over the pixel
(``super``, ``stochastic``: ray ``j`` in cell ``j`` of a g x g grid, row by row), the
sample variance over all rays counts the differences between the cells' means, which
stratification removes from the mean's error: on diffuse scenes at 16 spp it reported
4-5 times the seed-to-seed variance. With one ray per cell nothing measures a cell's own
variance directly, so the film uses a successive-difference estimator (Wolter,
*Introduction to Variance Estimation*, 2007, 8.2): along each row of cells the second
difference ``D = L_(j-2) - 2 L_(j-1) + L_j`` has ``E[D^2] = sigma^2_(j-2) + 4 sigma^2_(j-1)
+ sigma^2_j`` plus the square of the cells' means' own second difference, which is zero
where the radiance varies linearly across three cells, so ``D^2 / 6`` estimates a cell's
variance. The variance of the mean of ``n`` rays is then ``S mean(D^2 / 6) / n^2`` over
the ``S`` stratified rays, plus ``t s^2 / n^2`` for the ``t`` rays past the last full grid
(uniform over the pixel, ``s^2`` the sample variance of all rays). Its errors: high where
the radiance bends within three cells (an edge or a highlight inside the pixel); low
where a pixel's variance sits in the first or last column of cells, which the second
differences weight 1/6 of a middle column (a vertical edge in the first column of a 4 x
4 grid: about 0.4 of the true variance; the validation's local variance floor raises a
pixel's variance to its neighbourhood's mean, :mod:`rtref.validation.variance`).
Measured on whole images it is close to 1 (``validation/README.md``). Grids of fewer than
3 cells a row use pairs of neighbouring cells (``D = L_(j-1) - L_j``, ``E[D^2] / 2``:
high by half the square of the two cells' means' difference), and cells of several rays
pairs inside a cell (exact). Rays through the pixel centre (``none``) are independent:
the sample variance over ``n``, with ``n - 1`` degrees of freedom. The stated degrees of
freedom are the differences' (the uniform rays' sample variance has more).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rtref.core.backend import PCG32, Bool, Color3f, Float, TensorXf, UInt32, dr
from rtref.core.rng import seeded_streams
from rtref.device.scene import DeviceScene
from rtref.geometry.ray import Ray
from rtref.rendering.driver import CameraSamples, Pass, Timing, rehearse, timed
from rtref.rendering.frozen import FrozenSteps
from rtref.rendering.frozen import enabled as freezing_enabled

# radiance(scene, rays, sampler, active) -> Color3f
Estimator = Callable[[DeviceScene, Ray, PCG32, Bool], Color3f]


@dataclass
class FilmResult:
    image: TensorXf  # (H, W, 3) mean radiance
    variance: TensorXf  # (H, W, 3) variance of the mean
    spp: int
    timing: Timing = field(default_factory=Timing)
    dof: float | None = None  # of the variance estimate; None: spp - 1

    @property
    def variance_dof(self) -> float:
        return float(self.spp - 1) if self.dof is None else float(self.dof)


@dataclass(frozen=True)
class Differences:
    """Which differences of consecutive rays estimate the variance (module docstring):
    ``D_j = a L_(j-2) + b L_(j-1) + L_j`` for rays ``j < stratified`` whose ``m = j mod
    period`` has ``m >= start`` and, where ``odd``, is odd; ``E[D^2] = divisor
    sigma^2``."""

    a: float
    b: float
    period: int
    start: int
    odd: bool  # count only odd m: pairs (0, 1), (2, 3), ... inside a period
    stratified: int  # rays in full grids; the rest are uniform over the pixel
    divisor: float
    count: int  # differences per pixel
    dof: float  # of their sum of squares, for equal variances (Satterthwaite)

    @staticmethod
    def of(aa: str, plots: int, rays: int, spp: int) -> Differences | None:
        """The plan for a film of ``spp`` rays laid out by ``aa``; None where the rays
        are independent (``none``), or no difference can be formed."""
        if aa not in ("super", "stochastic") or spp < 2:
            return None
        g = plots
        per_cell = 1 if aa == "super" else rays
        run = g * g * per_cell
        full = spp if aa == "super" else (spp // run) * run
        if g >= 3 and per_cell == 1:
            # Second differences along each row of g cells; the last row may be partial.
            rows, tail = divmod(full, g)
            lengths = [g] * rows + ([tail] if tail >= 3 else [])
            count = sum(n - 2 for n in lengths)
            plan = Differences(1.0, -2.0, g, 2, False, full, 6.0, count,
                               _second_difference_dof(lengths))
        else:
            # Pairs of rays: inside a cell where it has several (the period is the
            # cell's rays, the last of an odd count unpaired), else neighbouring cells.
            period = per_cell if per_cell > 1 else 2
            count = (full // period) * (period // 2) + (full % period) // 2
            plan = Differences(0.0, -1.0, period, 1, True, full, 2.0, count, float(count))
        return plan if plan.count > 0 else None


def _second_difference_dof(lengths: list[int]) -> float:
    """``tr(A)^2 / tr(A^2)`` for ``A = sum_j d_j d_j^T`` over the overlapping second
    differences ``d_j`` of independent rows of values of equal variance, ``lengths[i]``
    values in row ``i`` (neighbouring differences correlate: lag 1 -4/6, lag 2 1/6)."""
    tr = sum(6.0 * (n - 2) for n in lengths)
    tr2 = sum(36.0 * (n - 2) + 32.0 * max(n - 3, 0) + 2.0 * max(n - 4, 0) for n in lengths)
    return tr * tr / tr2 if tr2 > 0 else 0.0


@dataclass
class PassInputs:
    """What differs between the passes of a film, as opaque Dr.Jit values, so that every
    pass runs (and a frozen pass replays) the same kernels: as literals, each would
    compile a kernel per pass. The pass's random streams (the halves of its state,
    :func:`rtref.core.rng.seeded_streams`), its samples ``first .. end``, and the merge's
    weights (:func:`_pass_step`)."""

    lo: UInt32
    hi: UInt32
    first: UInt32
    end: UInt32
    inv_k: Float | None = None
    inv_done: Float | None = None
    w: Float | None = None

    @staticmethod
    def of(samples: CameraSamples, p: Pass, done: int | None = None) -> PassInputs:
        """Pass ``p`` of ``samples``, to be merged after ``done`` samples per pixel
        (None: the only pass, merged into nothing)."""
        k = p.count
        lo, hi = samples.stream_state(p.index)
        first, end = (dr.opaque(UInt32, v) for v in (p.start, p.start + k))
        if done is None:
            return PassInputs(lo, hi, first, end)
        weights = (dr.opaque(Float, v) for v in (1 / k, 1 / done if done else 0.0,
                                                 done * k / (done + k)))
        return PassInputs(lo, hi, first, end, *weights)


def _trace_pass(scene: DeviceScene, radiance: Estimator, samples: CameraSamples, k: int,
                inputs: PassInputs, diff: Differences | None, last: tuple[Color3f, Color3f],
                merged: bool = True) -> tuple[Color3f, ...]:
    """Samples ``first .. first + k`` of every pixel (``inputs``): the sum of ``L``, the sum
    of squared deviations from their mean (Welford's update: ``E[L^2] - E[L]^2`` in
    float32 cancels to noise where the variance is below ~1e-7 of the squared mean), the
    sum of ``D^2`` of ``diff`` (:class:`Differences`), and the last two ``L``: ``last``
    is ``(L_(first-1), L_(first-2))``, from the previous pass. ``merged``: later passes
    merge the results (each channel then needs a variable of its own, :func:`_distinct`).

    One lane per pixel; a lane loops over its samples, so nothing is reduced across
    lanes (no atomics, no reduction kernels) and the pass is one kernel.
    """
    corner = samples.corners()
    rng = seeded_streams(samples.pixels, inputs.lo, inputs.hi, samples.lane_pixels())
    first = inputs.first
    d = diff or Differences(0.0, 0.0, 1, 1, False, 0, 1.0, 0, 1.0)
    # Opaque: every layout and pass reuses the kernel.
    ca, cb = dr.opaque(Float, d.a), dr.opaque(Float, d.b)
    period, first_d = dr.opaque(UInt32, d.period), dr.opaque(UInt32, d.start)
    parity = dr.opaque(UInt32, int(d.odd))
    stratified = dr.opaque(UInt32, d.stratified)
    n_pix = samples.pixels

    def step(j, rng, s1, mean, m2, p1, p2, d2):
        L = radiance(scene, samples.ray(corner, j, rng), rng, Bool(True))
        delta = L - mean
        mean = dr.fma(delta, dr.rcp(Float(j - first + 1)), mean)
        D = dr.fma(ca, p2, dr.fma(cb, p1, L))
        m = j % period
        counted = (j < stratified) & (m >= first_d) & ((m & parity) == parity)
        d2 = dr.select(counted, dr.fma(D, D, d2), d2)
        return j + 1, rng, s1 + L, mean, dr.fma(delta, L - mean, m2), L, p1, d2

    zero = dr.zeros(Color3f, n_pix)
    # Widened: an estimator with nothing to add (no light at all) returns a literal.
    state0 = (first, rng, zero, zero, zero, last[0] + zero,
              last[1] + zero, zero)
    if k == 1:
        out = step(*state0)
    else:
        end = inputs.end  # opaque: the last, shorter pass reuses the kernel
        out = dr.while_loop(state0, lambda j, *_: j < end, step,
                            labels=("j", "rng", "s1", "mean", "m2", "p1", "p2", "d2"),
                            label="rtref.samples", max_iterations=k)
    _, _, s1, _, m2, p1, p2, d2 = out
    out = (s1, m2, d2, p1, p2)
    return tuple(_distinct(c) for c in out) if merged else out


def _distinct(c: Color3f) -> Color3f:
    """``c`` with a variable of its own per channel. A grey estimate (one variable in
    all three channels) would reach the next kernel as fewer inputs than a coloured one,
    and that kernel would differ between the passes that follow it."""
    return c + dr.opaque(Color3f, 0.0)


def render_film(scene: DeviceScene, radiance: Estimator, samples: CameraSamples,
                progress=None, pure: bool = True, freeze: bool = True) -> FilmResult:
    """Average ``samples.spp`` camera samples per pixel through ``radiance``. ``pure``:
    tracing ``radiance`` has no side effects, so the first pass may be rehearsed
    (:func:`rtref.rendering.driver.rehearse`) and, where ``freeze``, later passes
    replay the first one's kernels (:func:`_pass_step`); an adjoint pass that scatters
    gradients as it is traced is not pure (the rehearsal's scatters would run). Renders
    whose values carry derivatives are not frozen (``freeze=False``): a frozen pass
    would replay kernels, not record the derivative graph. ``RTREF_FREEZE=0`` in the
    environment turns freezing off for every render
    (:func:`rtref.rendering.frozen.enabled`)."""
    W, H = scene.camera.width, scene.camera.height
    spp = samples.spp
    diff = Differences.of(samples.aa, samples.plots, samples.rays, spp)
    timing = Timing()
    with timed(timing):
        image, variance, dof = _accumulate(scene, radiance, samples, diff, progress, pure,
                                           pure and freeze and freezing_enabled())
    timing.samples = W * H * spp
    return FilmResult(image, variance, spp, timing, dof)


def _accumulate(scene, radiance: Estimator, samples: CameraSamples, diff: Differences | None,
                progress, pure: bool, frozen: bool) -> tuple[TensorXf, TensorXf, float | None]:
    W, H, spp = scene.camera.width, scene.camera.height, samples.spp
    done = 0
    passes = list(samples.passes())
    if len(passes) == 1:
        # One pass (one sample per pixel, or aa=none): its kernel is compiled once
        # either way, and it is the whole image; no rehearsal (its tracing would be a
        # good share of a small render's time), no merge, and no earlier rays: zeros
        # that the kernel folds (opaque zeros, here and for the merge, were 30 memsets,
        # a seventh of a small Whitted render).
        zero = dr.zeros(Color3f, W * H)
        p = passes[0]
        s1, m2, d2, *_ = _trace_pass(scene, radiance, samples, p.count,
                                     PassInputs.of(samples, p), diff, (zero, zero),
                                     merged=False)
        dr.eval(s1, m2, d2)
        sum1, done, k = s1, spp, p.count
        passes = []
    else:
        # Five arrays, not one: a variable passed twice would make the first pass's
        # kernels differ from the later ones'.
        sum1, m2, d2, *last = (dr.opaque(Color3f, 0.0, W * H) for _ in range(5))
    if passes and pure:
        p = passes[0]
        rehearse(lambda: _trace_pass(scene, radiance, samples, p.count,
                                     PassInputs.of(samples, p), diff, last))
    step = _pass_step(scene, radiance, samples, diff, frozen)
    for p in passes:
        k = p.count
        sum1, m2, d2, *last = step(k, PassInputs.of(samples, p, done), sum1, m2, d2, *last)
        done += k
        if done < spp and progress is not None:
            dr.sync_thread()  # the bar reports finished work, not queued kernels
            progress(k)
    shape = (H, W, 3)

    def tensor(c: Color3f) -> TensorXf:  # lanes to the image's pixels
        return TensorXf(dr.ravel(samples.to_pixels(c)), shape)

    mean = sum1 * dr.opaque(Float, 1 / spp)
    image = tensor(mean)
    dof = None
    if diff is not None:
        # The stratified rays' share from the differences, the rest's from the sample
        # variance (module docstring).
        tail = spp - diff.stratified
        var = (d2 * dr.opaque(Float, diff.stratified / (diff.divisor * diff.count * spp * spp))
               + dr.maximum(m2, 0.0) * dr.opaque(Float, tail / ((spp - 1) * spp * spp)))
        variance, dof = tensor(var), diff.dof
    elif spp > 1:
        # Variance of the mean: the sample variance over spp, divided by spp.
        var = dr.maximum(m2, 0.0) * dr.opaque(Float, 1 / ((spp - 1) * spp))
        variance = tensor(var)
    else:
        variance = dr.zeros(TensorXf, shape)
    dr.eval(image, variance)
    if progress is not None:
        dr.sync_thread()
        progress(k)
    return image, variance, dof


def _pass_step(scene, radiance: Estimator, samples: CameraSamples, diff: Differences | None,
               frozen: bool):
    """``step(k, inputs, sum1, m2, d2, *last)``: a pass of ``k`` samples per pixel of a
    multi-pass film, merged into the sums so far. Where ``frozen``, the step is frozen
    per ``k`` (:class:`rtref.rendering.frozen.FrozenSteps`): the first pass of each
    ``k`` records its kernels, and later ones replay them without tracing the estimator
    again (milliseconds of Python a pass). Everything that differs between passes of one
    ``k`` comes in ``inputs`` (:class:`PassInputs`). Not for a pass whose tracing has
    side effects of its own (an adjoint's scatters).
    """

    def step(k: int, inputs: PassInputs, sum1, m2, d2, *last):
        s1, m2_k, d2_k, *last = _trace_pass(scene, radiance, samples, k, inputs, diff,
                                            tuple(last))
        # The pass is its own kernel, the same for every pass: fused with the merge
        # below, it was compiled four times (first pass, second, the others, the last,
        # each merging differently), and an eye pass of photon mapping compiles in
        # seconds.
        dr.eval(s1, m2_k, d2_k, *last)
        # Chan et al.'s pairwise update: the passes' deviations about their own means,
        # plus what the difference of the means contributes. Every pass merges, the first
        # into zeros (weight 0), and is evaluated: one merge kernel for every pass and
        # sample count.
        delta = s1 * inputs.inv_k - sum1 * inputs.inv_done
        m2 = m2 + m2_k + delta * delta * inputs.w
        sum1 = sum1 + s1
        d2 = d2 + d2_k
        dr.eval(sum1, m2, d2)
        return (sum1, m2, d2, *last)

    return FrozenSteps(step, (scene, radiance, samples)) if frozen else step


def as_numpy(t: TensorXf) -> np.ndarray:
    return np.asarray(t, dtype=np.float32)
