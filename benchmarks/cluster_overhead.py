"""Per-job overhead of the Ray executor against this process, at the default job size.

A job of ``rtref validate SCENE...``'s default size: the path tracer at 16 spp (the
default budget) at the scene's own resolution. Both executors run the same jobs (seeds
of their own) with the same Dr.Jit thread count, one worker, after a warm-up job (kernels
compiled, scene loaded). The overhead of a job is the driver's round trip less the time
the runner itself took in the worker (serialising the job and its image, Ray's
scheduling, the result's transfer): the ratio to the local job's time is the goal (under
5 %). The executors take turns, ``--rounds`` rounds of ``--jobs`` jobs, so that a slow
spell of this shared machine falls on both; medians are printed.

    PYTHONPATH=src python benchmarks/cluster_overhead.py [--scene S] [--jobs 6] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import rtref  # noqa: F401  (before drjit: chooses libLLVM)

ROOT = Path(__file__).resolve().parent.parent


def timed_execute(job):
    """The study's runner, with its own call time in the result's machine record."""
    from rtref.study.execute import execute

    t0 = time.perf_counter()
    r = execute(job)
    r.machine = {**r.machine, "call_seconds": time.perf_counter() - t0}
    return r


def jobs(scene: Path, seeds):
    from rtref.study.jobs import Job, scene_digest

    d = scene_digest(scene)
    return [Job(str(scene), d, "path", (), spp=16, seed=s, version="bench") for s in seeds]


def run(executor, batch) -> list[tuple[float, float]]:
    """(round trip, runner's own time) of each job."""
    return [(r.machine["job_wall_seconds"], r.machine["call_seconds"])
            for _, r in executor.map(batch, timed_execute)]


def main() -> None:
    import drjit as dr
    import ray

    from rtref.study.cluster import LocalExecutor, RayExecutor

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", type=Path, default=ROOT / "scenes" / "cornell-diffuse.xml")
    p.add_argument("--jobs", type=int, default=6)
    p.add_argument("--rounds", type=int, default=3)
    a = p.parse_args()
    threads = os.cpu_count() or 1
    dr.set_thread_count(threads)
    ray.init(num_cpus=threads, include_dashboard=False, log_to_driver=False,
             logging_level="ERROR")
    local, remote = LocalExecutor(), RayExecutor(cpus_per_worker=threads, workers=1)
    with remote:
        run(local, jobs(a.scene, [10_000]))  # warm-up: compile, load
        run(remote, jobs(a.scene, [10_000]))
        lt, rt, ro = [], [], []
        seed = 0
        for _ in range(a.rounds):
            batch = list(range(seed, seed + a.jobs))
            seed += a.jobs
            lt += [w for w, _ in run(local, jobs(a.scene, batch))]
            got = run(remote, jobs(a.scene, batch))
            rt += [w for w, _ in got]
            ro += [w - c for w, c in got]
    ray.shutdown()
    jl, jr, over = statistics.median(lt), statistics.median(rt), statistics.median(ro)
    print(f"scene {a.scene.name}, path 16 spp, {threads} Dr.Jit threads, "
          f"{a.rounds} x {a.jobs} jobs each")
    print(f"local job wall time      {jl * 1e3:9.1f} ms (median)")
    print(f"ray job round trip       {jr * 1e3:9.1f} ms (median)")
    print(f"ray overhead per job     {over * 1e3:9.1f} ms (round trip - runner time, median)")
    print(f"overhead / local job     {over / jl:9.2%}   (goal < 5 %)")
    print(f"ray round trip / local   {jr / jl:9.3f}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
