"""Camera samples: which camera rays a render traces, in which passes, with which random
numbers, and how long it took.

Every renderer of an image (the film, adaptive antialiasing, SPPM's camera passes, the
differentiable render's replays) takes its camera rays from here, so that a sample is
the same ray with the same random numbers whichever of them traces it: the reverse-mode
render re-traces the primal's rays exactly, and two integrators at one seed see the same
sample positions.

A render of ``spp`` samples per pixel is cut into passes (:func:`pass_sizes`). Pass
``index`` draws from its own PCG32 streams, one per pixel, seeded from ``(seed, index)``
(:func:`pass_seed`, :func:`rtref.core.rng.lane_streams`), so pixels, passes and seeds
are independent and a render is reproducible. A pass has one lane per pixel, in the
order of :func:`rtref.device.camera.lane_pixels` (squares of pixels, not rows); the
pixel's stream goes with it, so the order changes no pixel's samples, and
:meth:`CameraSamples.to_pixels` puts the lanes' results back in the image's order.
Sample ``j`` of a pixel first draws two numbers for its position inside the pixel
(:func:`rtref.device.camera.sample_offsets`, laid out by the antialiasing mode), then
the integrator draws what it needs from the same stream.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from rtref.core.backend import PCG32, Array2f, Float, UInt32, dr, from_numpy
from rtref.core.rng import pass_state, seeded_streams
from rtref.device.camera import lane_pixels, pixel_lanes, sample_offsets
from rtref.geometry.ray import Ray

MAX_LANES = 1 << 22  # rays traced at once where rays are listed (adaptive AA)
MIN_PASSES = 8


def pass_seed(seed: int, index: int) -> int:
    """A 64-bit state for pass ``index`` of seed ``seed`` (well mixed, so that
    neighbouring seeds give unrelated streams); :func:`rtref.core.rng.lane_streams` makes
    the pass's per-lane streams from it."""
    h = hashlib.blake2b(f"rtref:{seed}:{index}".encode(), digest_size=8).digest()
    return int.from_bytes(h, "little")


def pass_sizes(spp: int) -> list[int]:
    """Rays per pixel in each pass: at least :data:`MIN_PASSES` passes where ``spp``
    allows, so that the progress bar moves."""
    k = max(1, -(-spp // MIN_PASSES))
    return [min(k, spp - done) for done in range(0, spp, k)]


@dataclass(frozen=True)
class Pass:
    """Samples ``start .. start + count`` of every pixel, drawn from pass ``index``'s
    streams."""

    index: int
    start: int
    count: int


@dataclass(frozen=True)
class CameraSamples:
    """The camera rays of a render of ``spp`` samples per pixel laid out by ``aa``
    (``plots`` cells per pixel side, ``rays`` per cell) at ``seed``."""

    camera: object  # rtref.device.camera.Camera
    aa: str
    plots: int
    rays: int
    spp: int
    seed: int

    @classmethod
    def of(cls, scene, opts, spp: int | None = None) -> CameraSamples:
        """The samples of ``scene`` (a device scene) with resolved options ``opts``."""
        return cls(scene.camera, opts.aa, opts.plots, opts.rays,
                   opts.spp if spp is None else spp, opts.seed)

    @property
    def pixels(self) -> int:
        return self.camera.width * self.camera.height

    def passes(self, sizes: list[int] | None = None) -> Iterator[Pass]:
        """The passes of ``sizes`` samples each (default :func:`pass_sizes`)."""
        start = 0
        for index, count in enumerate(pass_sizes(self.spp) if sizes is None else sizes):
            yield Pass(index, start, count)
            start += count

    def streams(self, index: int, lanes: int | None = None) -> PCG32:
        """Pass ``index``'s random streams: by default one per pixel, on the lane that
        renders it (:meth:`lane_pixels`); with ``lanes``, stream ``i`` on lane ``i``."""
        if lanes is not None:
            return seeded_streams(lanes, *self.stream_state(index))
        return seeded_streams(self.pixels, *self.stream_state(index), self.lane_pixels())

    def stream_state(self, index: int) -> tuple[UInt32, UInt32]:
        """Pass ``index``'s stream state as the opaque halves
        :func:`rtref.core.rng.seeded_streams` takes (a frozen pass's inputs)."""
        return pass_state(pass_seed(self.seed, index))

    # ---- One lane per pixel, in the order of rtref.device.camera.lane_pixels ----
    def _lane_xy(self) -> tuple[UInt32, UInt32]:
        return lane_pixels(dr.arange(UInt32, self.pixels), self.camera.width,
                           self.camera.height)

    def lane_pixels(self) -> UInt32:
        """The pixel each lane renders, as a row-major index."""
        x, y = self._lane_xy()
        return y * self.camera.width + x

    def corners(self) -> Array2f:
        """The film position of the top-left corner of each lane's pixel."""
        x, y = self._lane_xy()
        return Array2f(Float(x), Float(y))

    def to_pixels(self, values):
        """Per-lane ``values`` (one an image's pixel) in row-major pixel order."""
        W, H = self.camera.width, self.camera.height
        i = dr.arange(UInt32, self.pixels)
        return dr.gather(type(values), values, pixel_lanes(i % W, i // W, W, H))

    def to_lanes(self, values):
        """Row-major per-pixel ``values`` on the lanes that render their pixels."""
        return dr.gather(type(values), values, self.lane_pixels())

    def ray(self, corner: Array2f, j: UInt32, rng: PCG32) -> Ray:
        """Sample ``j`` of the pixels at ``corner``: two numbers from ``rng`` place it
        inside the pixel."""
        u = Array2f(rng.next_float32(), rng.next_float32())
        return self.camera.ray(corner + sample_offsets(self.aa, j, self.plots, self.rays,
                                                       u, self.spp))

    def one_at_a_time(self) -> Iterator[Ray]:
        """Every pixel's samples, one sample index at a time: the rays a pass traces,
        with the same random numbers, for a caller that must finish one sample before
        the next (reverse-mode AD through a recursion). Only the camera ray's numbers are
        reproduced: an integrator that draws from the stream after them would see another
        sample's numbers, so this serves deterministic integrators."""
        corner = self.corners()
        for p in self.passes():
            for j in range(p.start, p.start + p.count):
                rng = self.streams(p.index)
                if j > p.start:
                    rng.advance(dr.opaque(dr.auto.ad.Int64, 2 * (j - p.start)))
                yield self.ray(corner, dr.opaque(UInt32, j), rng)

    def listed(self, film: np.ndarray, first_pass: int) -> Iterator[tuple[slice, Ray, PCG32]]:
        """Camera rays through the film positions ``film`` (n, 2), in pixels, in chunks
        of at most :data:`MAX_LANES`; chunk ``i`` draws from pass ``first_pass + i``'s
        streams, one per ray."""
        for i, start in enumerate(range(0, len(film), MAX_LANES)):
            chunk = film[start:start + MAX_LANES]
            xy = Array2f(*(from_numpy(Float, chunk[:, a]) for a in range(2)))
            yield (slice(start, start + len(chunk)), self.camera.ray(xy),
                   self.streams(first_pass + i, len(chunk)))


def rehearse(trace: Callable[[], object]) -> None:
    """Trace a pass and drop it, so that the first pass runs the kernel of every later one.

    The first pass traced in a process compiles to a kernel with the same operations as
    the later passes' in another order (Dr.Jit reuses the indices of freed variables,
    and a kernel's order follows them), so the largest kernel of a render was compiled
    twice. Traced once and dropped first (milliseconds; no kernel runs), the first pass
    finds the indices as the later ones do. Only for a ``trace`` without side effects:
    a scatter it traced would still run."""
    trace()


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

    def add(self, other: Timing) -> None:
        """Count ``other`` (an earlier part of the same render) in this one."""
        self.wall += other.wall
        self.compile += other.compile
        self.execute += other.execute
        self.kernels += other.kernels


@contextmanager
def timed(timing: Timing):
    """Measure the block into ``timing``: its wall time, once the kernels it queued
    finished, and the compile time and count of the kernels it ran."""
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history_clear()
    t0 = time.perf_counter()
    try:
        yield timing
        dr.sync_thread()  # kernels run asynchronously: wait before reading the clock
    finally:
        timing.wall = time.perf_counter() - t0
        for entry in dr.kernel_history():  # milliseconds
            timing.compile += (entry.get("codegen_time", 0) + entry.get("backend_time", 0)) / 1e3
            timing.kernels += 1
        dr.set_flag(dr.JitFlag.KernelHistory, False)
        # Kernel history's execution times are per worker thread; wall time is what a
        # user waits for, so execution is the wall time not spent compiling.
        timing.execute = max(timing.wall - timing.compile, 0.0)
