"""How fast the photon kd-tree builds and answers k-nearest queries.

Usage::

    .venv/bin/python benchmarks/kdtree_speed.py [--photons 1000000] [--queries 1000000]
        [--k 50] [--repeats 5]

Two photon clouds of ``--photons`` points: uniform in the unit cube, and uniform on the
floor ``z = 0.25`` of it (every photon on one plane, the common case). Build: median wall
time of ``KDTree.build`` from device arrays (the first build of a process, which also
faults its memory in, is printed apart). Queries: photon positions drawn at random and
moved by a little noise (on the floor for the flat cloud), with the maximum radius at
which ``k`` photons are expected (a ball for the cube, a disc for the floor), and once
unbounded; median time of one ``knn`` call over all queries after a warm-up call (which
compiles), results evaluated. The queries are timed in random order and sorted along a
Morton curve (as neighbouring pixels of an eye pass are). Rates are given per wall
second and per CPU second of the process times its thread count (the latter is what
the machine delivers when no other process shares its cores). Goals: build
< 1 s for 10^6 photons; >= 5 million k = 50 queries per second. For scale, SciPy's
``cKDTree`` answers the same Morton-ordered queries (``k``, ``distance_upper_bound`` =
the radius, as many workers as Dr.Jit has threads; ``--scipy-queries`` of them), and its
rate is printed with rtref's over it.

At bc38082, on a quiet 2-core AMD EPYC without AVX-512: rtref 0.33 (cube) and 0.58
(floor) M queries/s in Morton order, 1.7 and 2.4 times SciPy's 0.19 and 0.24; the build
1.55 s and 1.39 s, over the goal (at ff7bd3d, before nodes split along their points'
extent, 0.89 s and 0.77 s; the queries were 0.31 and 0.67 M/s). Earlier in December 2026
on a 2-core AVX-512 machine: 1.03 and 2.17 M/s, 3.7-4.3 times SciPy's 0.28 and 0.50.
Switches in a copy of ``knn.py`` (floor, Morton): without the appends to the candidate
buffer 4.2 M/s instead of 2.4 (the appends
are scatters to lane-dependent local-memory slots), without the final squeeze 2.95, the
traversal alone (no bottom subtrees tested) 6.6; appending 32-bit node indices instead
of 64-bit keys made no difference.

Where the query time goes (10^6 photons, k = 50, radius as here, Morton order; measured
on the 2-core AVX-512 machine with counters in the loop, December 2026): a cube query
takes about 226 loop iterations (35 bottom subtrees, 325 points tested), a floor query
108; in the loop Dr.Jit 1.5 reads a node by four 4-byte gathers (a packet gather needs
no mask, and a symbolic loop always has one), about 75 cycles a SIMD packet; the final
squeeze took 15% (cube) to 35% (floor) of the time before it skipped empty blocks. Tried
and not kept, as no faster beyond the noise (+-15%): 4 or 5 bottom levels, a two-level
loop (inner nodes until a bottom subtree, then the subtree for the whole packet),
three gathers instead of four for bottom points, an early first squeeze, and a grid of
cell rows (half the k-th distance a side: 123 points tested instead of 325, but no
faster, and an unbounded search much slower).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import time

import numpy as np

import rtref  # noqa: F401  (before drjit: picks a working libLLVM)
from rtref.core.backend import Array3f, Float, dr
from rtref.photon.kdtree import KDTree
from rtref.photon.knn import knn


def morton_order(P: np.ndarray) -> np.ndarray:
    """Indices sorting the points along a 3-D Morton curve of 2^10 cells a side."""
    lo, hi = P.min(0), P.max(0)
    g = ((P - lo) / np.maximum(hi - lo, 1e-30) * 1023).astype(np.uint64)
    code = np.zeros(len(P), np.uint64)
    for b in range(10):
        for a in range(3):
            code |= ((g[:, a] >> np.uint64(b)) & np.uint64(1)) << np.uint64(3 * b + a)
    return np.argsort(code, kind="stable")


def device(P: np.ndarray) -> Array3f:
    return Array3f(*(Float(np.ascontiguousarray(P[:, a])) for a in range(3)))


def cpu_seconds() -> float:
    """CPU time of this process (all its threads): robust to other processes sharing
    the cores, unlike wall time."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def timed(f, repeats: int) -> tuple[float, float]:
    """Median wall and CPU seconds of ``f()`` over ``repeats`` calls."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), cpu_seconds()
        f()
        wall.append(time.perf_counter() - t0)
        cpu.append(cpu_seconds() - c0)
    return statistics.median(wall), statistics.median(cpu)


def build_time(pts: Array3f, repeats: int) -> KDTree:
    t0 = time.perf_counter()
    tree = KDTree.build(pts)
    first = time.perf_counter() - t0
    wall, cpu = timed(lambda: KDTree.build(pts), repeats)
    print(f"  build: {wall:.3f} s median wall ({first:.3f} s the first time), {cpu:.3f} "
          f"CPU-s; depth {tree.depth}  (goal < 1 s)")
    return tree


def query_rate(tree: KDTree, Q: np.ndarray, k: int, radius: float, order: str,
               repeats: int) -> float:
    """Print and return the queries per wall second."""
    Qo = Q if order == "random" else Q[morton_order(Q)]
    q = device(Qo)
    dr.eval(q)

    def run():
        nb = knn(tree, q, k, radius)
        dr.eval(nb)
        dr.sync_thread()
        return nb

    nb = run()  # compiles (or loads the cached kernel)
    wall, cpu = timed(run, repeats)
    found = float(dr.mean(Float(nb.count))[0])
    per_cores = len(Q) / cpu * dr.thread_count() / 1e6
    what = f"k={k}, {order} order" + (", unbounded" if radius == float("inf") else "")
    print(f"  {what}: {len(Q) / wall / 1e6:5.2f} M queries/s wall, "
          f"{per_cores:5.2f} M/s per {dr.thread_count()} CPU-s; {found:.1f} found on "
          f"average  (goal >= 5 M/s)")
    return len(Q) / wall


def scipy_rate(P: np.ndarray, Q: np.ndarray, k: int, radius: float) -> float:
    """SciPy cKDTree's k-nearest queries per wall second, Morton order, same bound."""
    from scipy.spatial import cKDTree

    T = cKDTree(P)
    Qo = Q[morton_order(Q)]
    t0 = time.perf_counter()
    T.query(Qo, k=k, distance_upper_bound=radius, workers=dr.thread_count())
    return len(Q) / (time.perf_counter() - t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--photons", type=int, default=1_000_000)
    ap.add_argument("--queries", type=int, default=1_000_000)
    ap.add_argument("--k", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scipy-queries", type=int, default=200_000,
                    help="queries for SciPy's cKDTree (0: skip it)")
    args = ap.parse_args(argv)
    n, nq, k = args.photons, args.queries, args.k
    rng = np.random.default_rng(args.seed)
    print(f"Dr.Jit {dr.__version__} ({dr.thread_count()} threads), {n} photons, {nq} "
          f"queries; load average {os.getloadavg()[0]:.1f}")
    for cloud in ("cube", "floor"):
        P = rng.random((n, 3), dtype=np.float32)
        if cloud == "floor":
            P[:, 2] = 0.25
            radius = np.sqrt(k / (np.pi * n))  # k expected in a disc of the unit square
        else:
            radius = np.cbrt(3 * k / (4 * np.pi * n))  # ... in a ball of the unit cube
        print(f"[{cloud}] max radius {radius:.4g}")
        pts = device(P)
        dr.eval(pts)
        tree = build_time(pts, args.repeats)
        Q = P[rng.integers(0, n, nq)] + rng.normal(0, 0.5 * radius, (nq, 3))
        if cloud == "floor":
            Q[:, 2] = 0.25
        Q = Q.astype(np.float32)
        rates = {order: query_rate(tree, Q, k, float(radius), order, args.repeats)
                 for order in ("random", "morton")}
        if args.scipy_queries:
            ref = scipy_rate(P, Q[:args.scipy_queries], k, float(radius))
            print(f"  SciPy cKDTree, morton order: {ref / 1e6:5.2f} M queries/s wall; "
                  f"rtref {rates['morton'] / ref:4.1f} times that")
        if cloud == "cube":  # an unbounded search, for comparison
            query_rate(tree, Q, k, float("inf"), "morton", args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
