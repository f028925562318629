"""One long render as ``K`` independent chunks (``rtref render SCENE --chunks K``), run by
any executor (:mod:`rtref.study.cluster`) and merged exactly.

Chunk ``i`` renders ``spp // K`` samples per pixel, one more for the first ``spp % K``,
at a seed of its own (:func:`chunk_seed`), so the chunks are independent renders and the
result does not depend on where, or in which order, they ran. ``K = 1`` is the render
itself, bit for bit.

Merging (:func:`merge`), with ``n_i`` samples in chunk ``i``, ``N = sum n_i``:

- the mean is ``sum n_i m_i / N``;
- unbiased integrators (every sample independent): Chan et al.'s parallel formula, as
  the film merges its passes (:mod:`rtref.rendering.film`). A chunk's variance of the
  mean ``v_i`` stands for the sum of squared deviations ``M2_i = v_i n_i (n_i - 1)``;
  ``M2 = sum M2_i + sum n_i (m_i - m)^2`` and the variance of the mean is
  ``M2 / (N (N - 1))``, with ``sum dof_i + K - 1`` degrees of freedom. For chunks of
  equal size its expectation is the merged mean's variance ``sum (n_i / N)^2 v_i``,
  stratified chunks included (the between-chunk term supplies what the chunks'
  stratification removed from each ``v_i``);
- photon mapping and SPPM: a chunk's samples share its photon map (or its chain), so its
  own variance misses the photons' noise; with ``K >= 2`` the chunks are independent
  estimates, and the variance of the mean is the spread between them,
  ``K / (K - 1) sum (n_i / N)^2 (m_i - m)^2`` (``K - 1`` degrees of freedom; for equal
  chunks the usual ``sum (m_i - m)^2 / (K (K - 1))``).

Photon mapping splits by independent photon maps: every chunk traces its own map of the
full photon count, so the merged image has one map's bias and ``1/K`` of its photon
noise. SPPM runs ``K`` independent chains of ``P / K`` passes. A chain's radius shrinks
with its own passes (``r^2 ~ n^-(1 - gamma)``, ``gamma = 2/3``: Knaus & Zwicker 2011), so
against one chain of ``P`` passes the average of the ``K`` chains has about ``K^(1/3)``
times the bias and ``K^(-1/3)`` times the variance (a chain of ``n`` passes: bias ~
``n^(-1/3)``, variance ~ ``n^(-2/3)``); both fall as ``P`` grows for a fixed ``K``, so the
average is consistent, and the spread of the chains gives SPPM the variance a single
chain cannot report.
"""

from __future__ import annotations

import functools
import hashlib
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from rtref.study.jobs import Job, JobResult

__all__ = ["ChunkResult", "Chunked", "chunk_jobs", "chunk_seed", "chunk_sizes", "merge",
           "render_chunks", "run_chunk"]


def chunk_sizes(spp: int, k: int) -> list[int]:
    """Samples per pixel of each of ``k`` chunks of an ``spp`` render (they differ by at
    most one)."""
    if k < 1 or k > spp:
        raise ValueError(f"--chunks {k}: expected 1 to spp ({spp}): every chunk renders "
                         "at least one sample per pixel")
    q, r = divmod(spp, k)
    return [q + (i < r) for i in range(k)]


def chunk_seed(seed: int, i: int, k: int) -> int:
    """Chunk ``i`` of ``k``'s seed: ``seed`` itself for one chunk; else drawn from
    ``(seed, i, k)`` in ``[2^31, 2^32)``, away from the small seeds renders use, so that
    no chunk shares random streams with a plain render or another chunk count."""
    if k == 1:
        return seed
    h = hashlib.blake2b(f"rtref-chunk:{seed}:{i}:{k}".encode(), digest_size=4).digest()
    return (1 << 31) | (int.from_bytes(h, "little") & 0x7FFF_FFFF)


def chunk_jobs(scene: str, given: dict, integrator: str, spp: int, seed: int,
               k: int) -> list[Job]:
    """The ``k`` chunks of a render of ``scene`` as jobs: ``given`` holds the options the
    user gave (not the scene's, which every worker reads from the file), without
    ``integrator``, ``spp`` and ``seed``."""
    from rtref.study.jobs import scene_digest
    from rtref.study.plan import version

    options = tuple(sorted((n, v) for n, v in given.items() if v is not None))
    digest, v = scene_digest(scene), version()
    return [Job(scene, digest, integrator, options, spp=n, seed=chunk_seed(seed, i, k),
                version=v, role="chunk")
            for i, n in enumerate(chunk_sizes(spp, k))]


@dataclass
class ChunkResult(JobResult):
    """A chunk's result and what its render chose and warned."""

    integrator: str = ""
    reason: str = ""
    effects: str = ""
    warnings: list = field(default_factory=list)


@functools.cache
def _load(path: str, allow_outside_paths: bool):
    import rtref

    return rtref.load(path, allow_outside_paths=allow_outside_paths)


def run_chunk(job: Job) -> ChunkResult:
    """Render one chunk in this process (any executor's runner). ``allow_outside_paths``
    among the job's options is the loader's, not the render's."""
    from rtref.core.machine import this_machine
    from rtref.rendering.render import render_result

    opts = dict(job.options)
    outside = bool(opts.pop("allow_outside_paths", False))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = _load(job.scene, outside)
        r = render_result(scene, integrator=job.integrator, spp=job.spp, seed=job.seed,
                          **opts)
    film = r.film
    mean = np.asarray(film.image, dtype=np.float32)
    var = np.asarray(film.variance, dtype=np.float32)
    return ChunkResult(mean, var, film.spp, film.timing.execute, film.timing.compile,
                       film.variance_dof, this_machine(), integrator=r.integrator,
                       reason=r.reason, effects=r.effects.describe(),
                       warnings=sorted({str(w.message) for w in caught}))


@dataclass
class Chunked:
    """A merged render: ``mean`` and ``variance`` of each pixel's mean (H, W, 3),
    float32; ``spp`` in all; ``dof`` of the variance; the chunks' results in chunk order;
    ``seconds`` and ``compile_seconds`` summed over the chunks and ``wall`` the driver's
    wall time."""

    mean: np.ndarray
    variance: np.ndarray
    spp: int
    dof: float
    chunks: list
    seconds: float = 0.0
    compile_seconds: float = 0.0
    wall: float = 0.0


def merge(results: list[JobResult], independent_samples: bool) -> tuple[np.ndarray, ...]:
    """``(mean, variance, dof)`` of the chunks ``results`` (module docstring).
    ``independent_samples``: every sample of every chunk is independent (the integrator
    is unbiased), else only the chunks are."""
    n = np.array([r.spp for r in results], dtype=np.float64)
    N, K = float(n.sum()), len(results)
    m = np.stack([np.asarray(r.mean, np.float64) for r in results])
    v = np.stack([np.zeros_like(m[0]) if r.variance is None
                  else np.asarray(r.variance, np.float64) for r in results])
    w = (n / N)[:, None, None, None]
    mean = (w * m).sum(axis=0)
    dev2 = (m - mean) ** 2
    if independent_samples:
        nn = n[:, None, None, None]
        m2 = (v * nn * (nn - 1)).sum(axis=0) + (nn * dev2).sum(axis=0)
        var = m2 / (N * (N - 1)) if N > 1 else np.zeros_like(mean)
        dof = sum(float(r.dof) if r.dof is not None else r.spp - 1.0 for r in results) + K - 1
    elif K >= 2:
        var = K / (K - 1) * (w * w * dev2).sum(axis=0)
        dof = float(K - 1)
    else:
        var = v[0]
        dof = float(results[0].dof) if results[0].dof is not None else results[0].spp - 1.0
    return mean.astype(np.float32), var.astype(np.float32), dof


def render_chunks(scene: str, k: int, given: dict | None = None, executor=None,
                  progress=None) -> Chunked:
    """Render ``scene`` as ``k`` chunks on ``executor`` (an entered
    :mod:`rtref.study.cluster` executor; default this process) and merge them. ``given``:
    the render options the user gave (None: not given), ``allow_outside_paths``
    included; ``progress(n)``: called with each chunk's samples as it arrives."""
    import rtref
    from rtref.integrators import registry
    from rtref.rendering.options import resolve_options
    from rtref.study.cluster import LocalExecutor

    given = dict(given or {})
    outside = bool(given.get("allow_outside_paths", False))
    render_given = {n: v for n, v in given.items() if n != "allow_outside_paths"}
    # Bad options fail here, before any chunk is sent.
    opts = resolve_options(rtref.load(scene, allow_outside_paths=outside), **render_given)
    rest = {n: v for n, v in render_given.items() if n not in ("integrator", "spp", "seed")}
    if outside:
        rest["allow_outside_paths"] = True
    jobs = chunk_jobs(str(scene), rest, opts.integrator, opts.spp, opts.seed, k)
    executor = LocalExecutor() if executor is None else executor
    t0 = time.perf_counter()
    results: dict[str, ChunkResult] = {}
    for job, result in executor.map(jobs, run_chunk):
        results[job.key()] = result
        if progress is not None:
            progress(job.spp)
    chunks = [results[j.key()] for j in jobs]
    name = chunks[0].integrator
    mean, var, dof = merge(chunks, registry.get(name).unbiased)
    return Chunked(mean, var, sum(c.spp for c in chunks), dof, chunks,
                   sum(c.seconds for c in chunks), sum(c.compile_seconds for c in chunks),
                   time.perf_counter() - t0)
