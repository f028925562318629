"""Where jobs run: in this process (:class:`LocalExecutor`, the default) or on a Ray
cluster (:class:`RayExecutor`, ``--cluster ray`` or ``--cluster ray://HOST:PORT``).

An executor takes jobs and a job runner (``execute(job) -> JobResult``, a module-level
function such as :func:`rtref.study.execute.execute`) and yields ``(job, result)`` pairs
as the results arrive, so that the caller stores each at once
(:class:`rtref.study.jobs.JobStore`): a lost driver or worker loses at most the jobs in
flight.

On Ray, each worker is a long-lived actor: its own process, which imports rtref (libLLVM
is chosen there as in any process, :mod:`rtref.core.llvm`), renders in the driver's
precision, and keeps its compiled kernels and loaded scenes warm from one job to the
next. Where the cluster has GPUs there is one actor per GPU (``num_gpus=1``: Dr.Jit's
CUDA backend); otherwise one per ``cpus_per_worker`` CPUs, each with that many Dr.Jit
threads, so that the actors of a node never run more threads than it has cores. A job
is sent to an idle actor only, so a job's round trip is its service time.

Faults. A worker that dies during a job (its process killed, its node lost) is replaced
by a new actor and the job is sent again, up to ``retries`` times; the job is yielded
once, whatever happened, and the store keeps the first result of a key. A job that fails
on its own input comes back as a result with ``error`` set (rtref.study.execute) and is
yielded once, never retried; one whose runner raised is raised here, as in this process.

A worker checks that a job's scene file has the digest the driver computed
(:func:`rtref.study.jobs.scene_digest`): on a cluster the scene's path must name the
same files on every node (a shared folder), and a node that sees other files refuses
rather than storing another scene's image under the job's key.
"""

from __future__ import annotations

import functools
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import replace

from rtref.study.jobs import Job, JobResult

__all__ = ["ClusterError", "LocalExecutor", "RayExecutor", "check_spec", "executor"]

Execute = Callable[[Job], JobResult]


class ClusterError(RuntimeError):
    """The cluster cannot be used (Ray missing, unreachable) or a job keeps killing its
    workers."""


def check_spec(spec: str) -> str:
    """``spec`` if it is ``local``, ``ray`` or ``ray://HOST:PORT``; else a ClusterError
    saying what is accepted."""
    if spec in ("local", "ray"):
        return spec
    if spec.startswith("ray://"):
        host, _, port = spec[len("ray://"):].rpartition(":")
        if host and port.isdigit():
            return spec
    raise ClusterError(f"--cluster {spec!r}: expected local, ray (RAY_ADDRESS or a local "
                       "Ray instance) or ray://HOST:PORT")


def executor(spec: str = "local", log=None):
    """The executor ``spec`` names (:func:`check_spec`); use it as a context manager."""
    spec = check_spec(spec)
    if spec == "local":
        return LocalExecutor()
    return RayExecutor(None if spec == "ray" else spec, log=log)


class LocalExecutor:
    """Every job in this process, one after the other."""

    name = "local"
    workers = 1

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc) -> None:
        pass

    def map(self, jobs: Iterable[Job], execute: Execute) -> Iterator[tuple[Job, JobResult]]:
        for job in jobs:
            t0 = time.perf_counter()
            result = execute(job)
            yield job, _stamped(result, "local", time.perf_counter() - t0, _here())


class RayExecutor:
    """Jobs on Ray actors (module docstring).

    Parameters
    ----------
    address : str or None
        ``ray://HOST:PORT``, or None: ``RAY_ADDRESS`` where it is set, else a local Ray
        instance of this executor's own (stopped on exit). A Ray already initialised in
        this process is used as it is, and left running.
    cpus_per_worker : int
        CPUs (and Dr.Jit threads) of one actor where the cluster has no GPU.
    workers : int or None
        How many actors; default: as many as the cluster's GPUs or CPUs allow.
    retries : int
        How many times a job is sent again after its worker died during it.
    num_cpus : int or None
        CPUs of a local instance (default: this machine's).
    """

    name = "ray"

    def __init__(self, address: str | None = None, cpus_per_worker: int = 1,
                 workers: int | None = None, retries: int = 3, num_cpus: int | None = None,
                 log=None) -> None:
        self.address = address
        self.cpus_per_worker = max(1, int(cpus_per_worker))
        self.workers = workers
        self.retries = retries
        self.num_cpus = num_cpus
        self.log = sys.stderr if log is None else log
        self.retried: list[str] = []  # keys of the jobs sent again, once per death
        self._owned = False  # a local instance of our own: shutdown stops it
        self._initialised = False  # we connected: shutdown disconnects (a cluster stays up)
        self._actors: list = []
        self._actor_options: dict = {}

    # ---- Connection ----
    def __enter__(self) -> RayExecutor:
        _ray()  # a missing Ray is said at once; the connection waits for a job
        return self

    def _connect(self) -> None:
        """Join or start Ray and start the actors, once: a run with nothing left to
        render starts nothing."""
        if self._actors:
            return
        ray = _ray()
        if not ray.is_initialized():
            address = self.address or os.environ.get("RAY_ADDRESS") or None
            try:
                if address is None:
                    ray.init(num_cpus=self.num_cpus or os.cpu_count(),
                             include_dashboard=False, log_to_driver=False,
                             logging_level="ERROR")
                    self._owned = True
                else:
                    ray.init(address=address, log_to_driver=False, logging_level="ERROR")
                self._initialised = True
            except Exception as e:  # Ray's connection errors have no common base
                raise ClusterError(f"--cluster ray: cannot connect to Ray at "
                                   f"{address or 'a new local instance'}: {e}") from e
        self._start_actors(ray)

    def __exit__(self, *exc) -> None:
        if not self._actors and not self._initialised:
            return
        ray = _ray()
        for actor in self._actors:
            try:
                ray.kill(actor)
            except Exception:  # already gone with its node
                pass
        self._actors = []
        if self._initialised:
            ray.shutdown()
            self._initialised = self._owned = False

    def _start_actors(self, ray) -> None:
        from rtref.core.backend import PRECISION

        total = ray.cluster_resources()
        gpus = int(total.get("GPU", 0))
        if gpus > 0:
            n, resources = gpus, {"num_gpus": 1, "num_cpus": 1}
            threads = 0  # CUDA: no CPU thread pool to size
        else:
            n = max(1, int(total.get("CPU", 1)) // self.cpus_per_worker)
            resources = {"num_cpus": self.cpus_per_worker}
            threads = self.cpus_per_worker
        n = n if self.workers is None else max(1, int(self.workers))
        env = {"RTREF_PRECISION": PRECISION}
        if os.environ.get("PYTHONPATH"):  # a checkout run with PYTHONPATH=src
            env["PYTHONPATH"] = os.environ["PYTHONPATH"]
        self._actor_options = {**resources, "runtime_env": {"env_vars": env},
                               "max_restarts": 0}
        self._threads = threads
        self._actors = [self._new_actor() for _ in range(n)]
        # Every actor has imported rtref before the first job: a broken worker
        # environment fails here with its error, not as a lost job.
        try:
            ray.get([a.info.remote() for a in self._actors])
        except ray.exceptions.RayError as e:
            raise ClusterError(f"--cluster ray: the workers could not start rtref: "
                               f"{_cause(e)}") from e

    def _new_actor(self):
        return _worker_class().options(**self._actor_options).remote(self._threads)

    def worker_info(self) -> list[dict]:
        """Each actor's host, process id, backend and thread count."""
        self._connect()
        return _ray().get([a.info.remote() for a in self._actors])

    # ---- Jobs ----
    def map(self, jobs: Iterable[Job], execute: Execute) -> Iterator[tuple[Job, JobResult]]:
        pending = deque(jobs)
        if not pending:
            return
        self._connect()
        ray = _ray()
        deaths: dict[str, int] = {}
        idle = deque(self._actors)
        flying: dict = {}  # object ref -> (job, actor, sent at)
        yielded: set[str] = set()
        try:
            while pending or flying:
                while pending and idle:
                    job, actor = pending.popleft(), idle.popleft()
                    # The path as the driver sees it: a worker's working folder may differ.
                    sent = replace(job, scene=os.path.abspath(job.scene))
                    flying[actor.run.remote(execute, sent)] = (job, actor, time.perf_counter())
                done, _ = ray.wait(list(flying), num_returns=1)
                ref = done[0]
                job, actor, sent = flying.pop(ref)
                try:
                    result, where = ray.get(ref)
                except ray.exceptions.RayActorError as e:
                    key = job.key()
                    deaths[key] = deaths.get(key, 0) + 1
                    replacement = self._new_actor()
                    self._actors = [replacement if a is actor else a for a in self._actors]
                    if deaths[key] > self.retries:
                        raise ClusterError(
                            f"job {key}: its worker died {deaths[key]} times "
                            f"(last: {_cause(e)}); not sent again") from e
                    self.retried.append(key)
                    print(f"rtref: worker lost during job {key} ({_cause(e)}); sending it "
                          f"again ({deaths[key]} of {self.retries})", file=self.log,
                          flush=True)
                    pending.appendleft(job)
                    idle.append(replacement)
                    continue
                except ray.exceptions.RayTaskError as e:
                    raise e.as_instanceof_cause() from None
                idle.append(actor)
                key = job.key()
                if key in yielded:  # cannot happen with one result per send; kept safe
                    continue
                yielded.add(key)
                yield job, _stamped(result, "ray", time.perf_counter() - sent, where)
        finally:
            for ref in flying:  # the actors are killed on exit; this stops their work
                try:
                    ray.cancel(ref)
                except Exception:  # already finished, or its actor gone
                    pass


def job_times(store, jobs: Iterable[Job]) -> list[dict]:
    """The stored timings of ``jobs``' finished entries, in their order: ``seconds``,
    ``compile_seconds`` and, where the run recorded them, ``executor`` and
    ``job_wall_seconds`` (:func:`_stamped`)."""
    import json

    out = []
    for job in jobs:
        try:
            record = json.loads((store.path(job) / "job.json").read_text())
        except (OSError, ValueError):
            continue
        r, m = record.get("result", {}), record.get("machine", {})
        if r.get("error") is not None:
            continue
        out.append({"seconds": float(r["seconds"]),
                    "compile_seconds": float(r["compile_seconds"]),
                    "executor": m.get("executor"), "job_wall_seconds": m.get("job_wall_seconds")})
    return out


def _stamped(result: JobResult, executor: str, wall: float, where: str) -> JobResult:
    """``result`` with where it ran and its round trip (seconds: the job's whole time as
    the driver saw it, scene loading and transfers included) in its machine record."""
    result.machine = {**result.machine, "executor": executor, "worker": where,
                      "job_wall_seconds": wall}
    return result


def _here() -> str:
    import socket

    return f"{socket.gethostname()}:{os.getpid()}"


def _cause(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


def _ray():
    try:
        import ray
    except ImportError:
        raise ClusterError("--cluster ray needs Ray: pip install 'rtref[cluster]' (or "
                           "pip install 'ray[client]')") from None
    return ray


@functools.cache
def _worker_class():
    """The actor class, made on first use so that importing this module needs no Ray."""
    ray = _ray()

    class Worker:
        """One long-lived render process (module docstring)."""

        def __init__(self, threads: int) -> None:
            import rtref  # noqa: F401  (chooses libLLVM before Dr.Jit loads it)
            from rtref.core.backend import dr

            self.backend = "cuda" if dr.has_backend(dr.JitBackend.CUDA) else "llvm"
            if self.backend == "llvm" and threads > 0:
                dr.set_thread_count(threads)
            self.threads = threads
            self.where = _here()
            self.digests: dict[str, str] = {}

        def info(self) -> dict:
            return {"worker": self.where, "backend": self.backend, "threads": self.threads}

        def run(self, execute: Execute, job: Job) -> tuple[JobResult, str]:
            from rtref.study.jobs import scene_digest

            if job.scene not in self.digests:
                try:
                    self.digests[job.scene] = scene_digest(job.scene)
                except OSError:
                    self.digests[job.scene] = ""  # the runner reports the missing file
            digest = self.digests[job.scene]
            if digest and job.scene_digest and digest != job.scene_digest:
                raise ClusterError(f"{job.scene}: worker {self.where} reads another scene "
                                   f"(digest {digest}, the driver's {job.scene_digest}); "
                                   "the scene must be the same files on every node")
            return execute(job), self.where

    return ray.remote(Worker)
