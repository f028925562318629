"""The film: camera rays in passes, per-pixel mean and variance, progress and timing.

A pass traces ``k`` rays for every pixel, one lane per pixel looping over its samples,
so memory is bounded by the resolution for any sample count. Each pass
draws from its own PCG32 streams, one per pixel, seeded from ``(seed, pass, pixel)``
(:func:`rtref.rng.lane_streams`), so pixels, passes and seeds are independent and a
render is reproducible. The seed enters the kernel as an opaque
value: every full pass runs the same compiled kernel.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rtref.backend import PCG32, Array2f, Bool, Color3f, Float, TensorXf, UInt32, dr
from rtref.camera import pixel_coords, sample_offsets
from rtref.device import DeviceScene
from rtref.geometry.ray import Ray
from rtref.rng import lane_streams

MAX_LANES = 1 << 22  # rays traced at once where rays are listed (adaptive AA)
MIN_PASSES = 8

# radiance(scene, rays, sampler, active) -> Color3f
Estimator = Callable[[DeviceScene, Ray, PCG32, Bool], Color3f]


def pass_seed(seed: int, index: int) -> int:
    """A 64-bit state for pass ``index`` of seed ``seed`` (well mixed, so that
    neighbouring seeds give unrelated streams); :func:`rtref.rng.lane_streams` makes the
    pass's per-lane streams from it."""
    h = hashlib.blake2b(f"rtref:{seed}:{index}".encode(), digest_size=8).digest()
    return int.from_bytes(h, "little")


@dataclass
class Timing:
    """Wall time of a render, split by Dr.Jit's kernel history."""

    wall: float = 0.0
    compile: float = 0.0  # code generation + LLVM/CUDA compilation, seconds
    execute: float = 0.0  # the rest of the wall time: tracing, kernel launches, seconds
    kernels: int = 0
    samples: int = 0  # camera rays traced

    @property
    def samples_per_second(self) -> float:
        return self.samples / self.execute if self.execute > 0 else float("nan")


def start_kernel_history() -> None:
    """Record kernel compile and run times from now on (see :func:`collect_kernel_times`)."""
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history_clear()


def collect_kernel_times(timing: Timing) -> None:
    """Add the recorded kernels' times (Dr.Jit reports milliseconds) and stop recording."""
    for entry in dr.kernel_history():
        timing.compile += (entry.get("codegen_time", 0) + entry.get("backend_time", 0)) / 1e3
        timing.kernels += 1
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    # Kernel history's execution times are per worker thread; wall time is what a user
    # waits for, so execution is the wall time not spent compiling.
    timing.execute = max(timing.wall - timing.compile, 0.0)


@dataclass
class FilmResult:
    image: TensorXf  # (H, W, 3) mean radiance
    variance: TensorXf  # (H, W, 3) variance of the mean
    spp: int
    timing: Timing = field(default_factory=Timing)


def _trace_pass(scene: DeviceScene, radiance: Estimator, aa: str, plots: int, rays: int,
                state: int, start: int, k: int, spp: int) -> tuple[Color3f, Color3f]:
    """The sum of ``L`` over samples ``start .. start + k`` of every pixel, and the sum of
    squared deviations from their mean (Welford's update: ``E[L^2] - E[L]^2`` in float32
    cancels to noise where the variance is below ~1e-7 of the squared mean).

    One lane per pixel; a lane loops over its ``k`` samples, so nothing is reduced
    across lanes (no atomics, no reduction kernels) and the pass is one kernel.
    """
    W, n_pix = scene.camera.width, scene.camera.width * scene.camera.height
    pixel = dr.arange(UInt32, n_pix)
    corner = pixel_coords(pixel, W)
    rng = lane_streams(n_pix, state)

    def sample(j: UInt32, rng: PCG32) -> Color3f:
        u = Array2f(rng.next_float32(), rng.next_float32())
        film = corner + sample_offsets(aa, j, plots, rays, u, spp)
        return radiance(scene, scene.camera.ray(film), rng, Bool(True))

    j = dr.opaque(UInt32, start)
    if k == 1:
        # Widened: an estimator with nothing to add (no light at all) returns a literal.
        L = sample(j, rng) + dr.zeros(Color3f, n_pix)
        return L, dr.zeros(Color3f, n_pix)
    # ---- Loop state ----
    s1 = dr.zeros(Color3f, n_pix)  # sum of L
    mean = dr.zeros(Color3f, n_pix)  # running mean of L (Welford)
    m2 = dr.zeros(Color3f, n_pix)  # sum of squared deviations from it
    first = dr.opaque(UInt32, start)
    end = dr.opaque(UInt32, start + k)  # opaque: the last, shorter pass reuses the kernel

    def body(j, rng, s1, mean, m2):
        L = sample(j, rng)
        delta = L - mean
        mean = dr.fma(delta, dr.rcp(Float(j - first + 1)), mean)
        return j + 1, rng, s1 + L, mean, dr.fma(delta, L - mean, m2)

    _, _, s1, _, m2 = dr.while_loop((j, rng, s1, mean, m2), lambda j, *_: j < end, body,
                                    labels=("j", "rng", "s1", "mean", "m2"),
                                    label="rtref.samples", max_iterations=k)
    return s1, m2


def render_film(scene: DeviceScene, radiance: Estimator, spp: int, aa: str, plots: int,
                rays: int, seed: int, progress=None) -> FilmResult:
    """Average ``spp`` camera rays per pixel (laid out by ``aa``) through ``radiance``."""
    W, H = scene.camera.width, scene.camera.height
    # At least MIN_PASSES passes where spp allows, so that the progress bar moves.
    spp_pass = max(1, -(-spp // MIN_PASSES))
    timing = Timing()
    start_kernel_history()
    t0 = time.perf_counter()
    sum1 = m2 = None
    done, index = 0, 0
    while done < spp:
        k = min(spp_pass, spp - done)
        s1, m2_k = _trace_pass(scene, radiance, aa, plots, rays, pass_seed(seed, index), done,
                               k, spp)
        # The pass is its own kernel, the same for every pass: fused with the merge
        # below, it was compiled four times (first pass, second, the others, the last,
        # each merging differently), and an eye pass of photon mapping compiles in
        # seconds.
        dr.eval(s1, m2_k)
        if sum1 is None:
            sum1, m2 = s1, m2_k
        else:
            # Chan et al.'s pairwise update: the passes' deviations about their own means,
            # plus what the difference of the means contributes.
            # The counts are opaque: as literals they would compile a kernel per pass.
            inv_k, inv_done, w = (dr.opaque(Float, v)
                                  for v in (1 / k, 1 / done, done * k / (done + k)))
            delta = s1 * inv_k - sum1 * inv_done
            m2 = m2 + m2_k + delta * delta * w
            sum1 = sum1 + s1
        done += k
        index += 1
        if done < spp:
            dr.eval(sum1, m2)
            if progress is not None:
                dr.sync_thread()  # the bar reports finished work, not queued kernels
                progress(k)
    shape = (H, W, 3)
    mean = sum1 * dr.opaque(Float, 1 / spp)
    image = TensorXf(dr.ravel(mean), shape)
    if spp > 1:
        # Variance of the mean: the sample variance over spp, divided by spp.
        var = dr.maximum(m2, 0.0) * dr.opaque(Float, 1 / ((spp - 1) * spp))
        variance = TensorXf(dr.ravel(var), shape)
    else:
        variance = dr.zeros(TensorXf, shape)
    dr.eval(image, variance)
    dr.sync_thread()  # kernels run asynchronously: wait before reading the clock
    if progress is not None:
        progress(k)
    timing.wall = time.perf_counter() - t0
    collect_kernel_times(timing)
    timing.samples = W * H * spp
    return FilmResult(image, variance, spp, timing)


def as_numpy(t: TensorXf) -> np.ndarray:
    return np.asarray(t, dtype=np.float32)
