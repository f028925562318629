"""The film: camera rays in passes, per-pixel mean and variance, progress and timing.

A pass traces ``spp_pass`` rays for every pixel (at most ``MAX_LANES`` rays in all), so
memory stays bounded for any sample count. Lanes are pixel-major: lane ``k`` belongs to
pixel ``k // spp_pass`` and is that pixel's sample ``start + k % spp_pass``. Each pass
draws from its own PCG32 streams seeded from ``(seed, pass)``, so passes and seeds are
independent and a render is reproducible. The seed enters the kernel as an opaque
value: every full pass runs the same compiled kernel.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rtref.backend import PCG32, Array2f, Bool, Color3f, Float, TensorXf, UInt32, UInt64, dr
from rtref.camera import pixel_coords, sample_offsets
from rtref.device import DeviceScene
from rtref.geometry.ray import Ray

MAX_LANES = 1 << 22
MIN_PASSES = 8

# radiance(scene, rays, sampler, active) -> Color3f
Estimator = Callable[[DeviceScene, Ray, PCG32, Bool], Color3f]


def pass_seed(seed: int, index: int) -> int:
    """A 64-bit PCG32 initial state for pass ``index`` of seed ``seed`` (well mixed, so
    that neighbouring seeds give unrelated streams)."""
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


def render_film(scene: DeviceScene, radiance: Estimator, spp: int, aa: str, plots: int,
                rays: int, seed: int, progress=None) -> FilmResult:
    """Average ``spp`` camera rays per pixel (laid out by ``aa``) through ``radiance``."""
    W, H = scene.camera.width, scene.camera.height
    n_pix = W * H
    # At least MIN_PASSES passes where spp allows, so that the progress bar moves.
    spp_pass = max(1, min(spp, MAX_LANES // n_pix, -(-spp // MIN_PASSES)))
    # Interleaved RGB sums of L and L^2, laid out as the (H, W, 3) image.
    sum1 = dr.zeros(Float, 3 * n_pix)
    sum2 = dr.zeros(Float, 3 * n_pix)
    timing = Timing()
    start_kernel_history()
    t0 = time.perf_counter()
    done, index = 0, 0
    while done < spp:
        k = min(spp_pass, spp - done)
        lane = dr.arange(UInt32, n_pix * k)
        # k is opaque: the last, shorter pass runs the same kernel.
        k_var = dr.opaque(UInt32, k)
        pixel = lane // k_var
        j = lane % k_var + dr.opaque(UInt32, done)
        rng = PCG32(n_pix * k, dr.opaque(UInt64, pass_seed(seed, index)))
        u = Array2f(rng.next_float32(), rng.next_float32())
        film = pixel_coords(pixel, W) + sample_offsets(aa, j, plots, rays, u)
        L = radiance(scene, scene.camera.ray(film), rng, Bool(True))
        # Accumulating in the same kernel that traces (one kernel per pass).
        for c in range(3):
            dr.scatter_add(sum1, L[c], pixel * 3 + c)
            dr.scatter_add(sum2, L[c] * L[c], pixel * 3 + c)
        dr.eval(sum1, sum2)
        done += k
        index += 1
        if progress is not None:
            dr.sync_thread()  # the bar reports finished work, not queued kernels
            progress(k)
    dr.sync_thread()  # kernels run asynchronously: wait before reading the clock
    timing.wall = time.perf_counter() - t0
    collect_kernel_times(timing)
    timing.samples = n_pix * spp
    mean = sum1 / spp
    if spp > 1:
        # Variance of the mean: the sample variance over spp.
        var = dr.maximum(sum2 / spp - mean * mean, 0.0) / (spp - 1)
    else:
        var = dr.zeros(Float, 3 * n_pix)
    shape = (H, W, 3)
    return FilmResult(TensorXf(mean, shape), TensorXf(var, shape), spp, timing)


def as_numpy(t: TensorXf) -> np.ndarray:
    return np.asarray(t, dtype=np.float32)
