"""Jobs on a Ray cluster (``--cluster ray``) and chunked renders (``render --chunks K``):
the same numbers as in this process, exact merges, a killed worker's job redone once,
a job failing on its input reported once (shared/spec/interfaces.md).

Ray runs as one local instance for the module (two CPUs, no dashboard), stopped at the
end; the executors join it. One test starts ``rtref render --cluster ray`` in a process
of its own, which starts and stops its own instance."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import ray  # the test extra installs it: missing, the tests fail rather than skip

from helpers import STUDY_ARGS as ARGS
from helpers import STUDY_SCENE as SCENE
from rtref.cli import main
from rtref.rendering.chunks import chunk_jobs, chunk_seed, chunk_sizes, merge, render_chunks
from rtref.study.cluster import LocalExecutor, RayExecutor
from rtref.study.execute import execute
from rtref.study.jobs import Job, JobResult, JobStore, scene_digest
from rtref.study.report import scale_model
from rtref.study.run import run_jobs

ROOT = Path(__file__).parent.parent


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             logging_level="ERROR")
    yield
    ray.shutdown()


@pytest.fixture
def scene(tmp_path):
    p = tmp_path / "s.xml"
    p.write_text(SCENE)
    return p


def _jobs(scene, n=4, spp=4):
    d = scene_digest(scene)
    return [Job(str(scene), d, "path", (("height", 12), ("max_depth", 3), ("width", 16)),
                spp=spp, seed=s, version="test") for s in range(n)]


def test_a_comparison_on_ray_gives_the_local_verdicts_and_numbers(cluster, scene, tmp_path):
    """``rtref validate SCENE --cluster ray`` against the same command in this process.
    Fails if a worker renders another job than the one sent (another seed, option or
    scene), if a job is lost or stored twice, or if the store gets another image than a
    local render of the key (renders are deterministic per seed)."""
    out = {}
    for where in ("local", "ray"):
        out[where] = tmp_path / where
        assert main(["validate", str(scene), *ARGS, "--cluster", where,
                     "-o", str(out[where])]) == 0
    a, b = (json.loads((out[w] / "summary.json").read_text()) for w in ("local", "ray"))
    for key in ("relmse", "mape", "flip", "rendered_spp", "job"):
        assert [r[key] for r in a["runs"]] == [r[key] for r in b["runs"]], key
    assert [(v["integrator"], v["status"], v["p_value"]) for v in a["verdicts"]] == \
           [(v["integrator"], v["status"], v["p_value"]) for v in b["verdicts"]]
    la, lb = JobStore(out["local"] / "jobs"), JobStore(out["ray"] / "jobs")
    assert la.entries() == lb.entries()
    for name in la.entries():
        with np.load(la.folder / name / "image.npz") as x, \
                np.load(lb.folder / name / "image.npz") as y:
            assert x.files == y.files and all(np.array_equal(x[f], y[f]) for f in x.files)
        rec = json.loads((lb.folder / name / "job.json").read_text())
        assert rec["machine"]["executor"] == "ray"
    # The scale model: the measured overhead, and 1 to 64 workers modelled.
    scale = b["scale"]
    assert scale["jobs"] == len(lb.entries()) and "ray" in scale["overhead"]
    assert [r["workers"] for r in scale["model"]] == [1, 2, 4, 8, 16, 32, 64]
    assert "Scale model" in (out["ray"] / "index.html").read_text()


def _pairwise_chan(chunks):
    """The chunks merged one by one, as the film merges passes: (n, mean, M2)."""
    n, mean, m2 = 0, None, None
    for c in chunks:
        k = c.spp
        mk = np.asarray(c.mean, np.float64)
        m2k = np.asarray(c.variance, np.float64) * k * (k - 1)
        if mean is None:
            n, mean, m2 = k, mk, m2k
            continue
        delta = mk - mean
        mean = mean + delta * k / (n + k)
        m2 = m2 + m2k + delta * delta * n * k / (n + k)
        n += k
    return n, mean, m2 / (n * (n - 1))


def test_a_chunked_render_equals_its_chunks_merge_wherever_it_ran(cluster, scene):
    """A 30-spp render in 4 chunks (8, 8, 7, 7 spp): on Ray it equals the local chunked
    render bit for bit; its mean and variance equal the chunks merged one at a time by
    Chan's update (an independent implementation), and it is statistically the same
    image as the unchunked render (rtref compare's test, alpha 0.01, fixed seeds). Fails
    if a chunk's seed or size depends on where it ran, if the merge weighs the chunks
    equally or drops the between-chunk term, or if the chunks share random streams
    (their spread would be too small for their variances)."""
    from rtref.validation.stats import Estimate, compare

    given = {"integrator": "path", "spp": 30, "seed": 3}
    local = render_chunks(str(scene), 4, given)
    with RayExecutor(workers=2) as ex:
        remote = render_chunks(str(scene), 4, given, ex)
    assert [c.spp for c in local.chunks] == [8, 8, 7, 7]
    assert np.array_equal(local.mean, remote.mean)
    assert np.array_equal(local.variance, remote.variance)
    n, mean, var = _pairwise_chan(local.chunks)
    assert n == local.spp == 30
    np.testing.assert_allclose(local.mean, mean, rtol=2e-6, atol=1e-7)
    np.testing.assert_allclose(local.variance, var, rtol=2e-5, atol=1e-9)
    # Seeds: every chunk its own, none the plain render's.
    seeds = [chunk_seed(3, i, 4) for i in range(4)]
    assert len(set(seeds)) == 4 and 3 not in seeds
    one = render_chunks(str(scene), 1, {**given, "seed": 11})
    est = compare(Estimate(local.mean, local.variance, n=local.spp, dof=local.dof),
                  Estimate(one.mean, one.variance, n=one.spp, dof=one.dof), alpha=0.01,
                  metrics=False)
    assert est.verdict == "same", (est.p_value, est.test)


def test_the_merge_is_the_pooled_mean_and_variance():
    """Brute force: samples drawn here, split into unequal chunks; the merge of the
    chunks' means and variances of the mean equals the mean and the variance of the mean
    of all the samples pooled (independent samples), and for chunks that share noise the
    variance is the spread of the chunk means. Fails if a chunk is weighted by anything
    but its samples or the between-chunk term is missing."""
    rng = np.random.default_rng(5)
    x = rng.gamma(2.0, 1.0, size=(29, 2, 3, 3)) + np.linspace(0, 1, 3)
    sizes = [10, 9, 6, 4]
    parts = np.split(x, np.cumsum(sizes)[:-1])
    chunks = [JobResult(p.mean(0), p.var(0, ddof=1) / len(p), len(p), 0.0, 0.0)
              for p in parts]
    mean, var, dof = merge(chunks, True)
    np.testing.assert_allclose(mean, x.mean(0), rtol=1e-6)
    np.testing.assert_allclose(var, x.var(0, ddof=1) / len(x), rtol=1e-5)
    assert dof == len(x) - 1
    equal = [JobResult(p.mean(0), None, 8, 0.0, 0.0) for p in np.split(x[:28], 4)]
    mean, var, dof = merge(equal, False)
    means = np.stack([c.mean for c in equal])
    np.testing.assert_allclose(var, means.var(0, ddof=1) / 4, rtol=1e-5)
    assert dof == 3
    assert chunk_sizes(30, 4) == [8, 8, 7, 7]
    with pytest.raises(ValueError, match="--chunks 5"):
        chunk_sizes(4, 5)


def test_sppm_chains_get_a_variance_from_their_spread(scene):
    """SPPM in 2 chunks: two chains of half the passes each, whose spread is the
    variance (a single chain reports none). Fails if the chains share their random
    numbers (zero spread) or the passes are not split."""
    given = {"integrator": "sppm", "spp": 4, "photons": 2000, "seed": 1}
    r = render_chunks(str(scene), 2, given)
    assert [c.spp for c in r.chunks] == [2, 2] and r.dof == 1
    lit = r.mean > 1e-3
    assert (r.variance[lit] > 0).mean() > 0.9
    a, b = (np.asarray(c.mean, np.float64) for c in r.chunks)
    np.testing.assert_allclose(r.variance, ((a - b) / 2) ** 2, rtol=1e-5, atol=1e-12)


def _killable(marker: str, slow_key: str):
    """A job runner that, the first time it gets ``slow_key``'s job, writes its process
    id to ``marker`` and waits, so that the test can kill it mid-job."""
    def run(job):
        if job.key() == slow_key and not os.path.exists(marker):
            with open(marker + ".tmp", "w") as f:
                f.write(str(os.getpid()))
            os.rename(marker + ".tmp", marker)
            time.sleep(30)
        return execute(job)
    return run


def test_a_worker_killed_mid_job_loses_and_duplicates_nothing(cluster, scene, tmp_path):
    """SIGKILL to the actor's process while it renders a job: the job is sent again to a
    new worker, once, and the store ends with every job exactly once, each the image a
    local render gives. Fails if the lost job is skipped (an entry missing), stored
    twice or under another key, or if the executor gives up on a worker's death."""
    jobs = _jobs(scene, 5)
    marker = str(tmp_path / "pid")
    store = JobStore(tmp_path / "jobs")
    killed = []

    def killer():
        t0 = time.monotonic()
        while not os.path.exists(marker) and time.monotonic() - t0 < 120:
            time.sleep(0.05)
        pid = int(Path(marker).read_text())
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    log = open(tmp_path / "log", "w+")
    with RayExecutor(workers=2, log=log) as ex:
        pids = {w["worker"].rsplit(":", 1)[1] for w in ex.worker_info()}
        assert run_jobs(jobs, store, _killable(marker, jobs[2].key()), log=log,
                        executor=ex) == 5
        retried = list(ex.retried)
    t.join(5)
    assert killed and str(killed[0]) in pids
    assert retried == [jobs[2].key()]
    log.seek(0)
    assert "worker lost during job" in log.read()
    assert store.entries() == sorted(j.key() for j in jobs)
    assert not [p for p in store.folder.iterdir() if p.name.startswith(".")]
    for job in jobs:
        mine = execute(job)
        assert np.array_equal(store.get(job).mean, mine.mean), job.key()


def _counting(log: str, fail: str | None = None):
    def run(job):
        with open(log, "a") as f:
            f.write(job.key() + "\n")
        if fail is not None:
            raise ValueError(fail)
        return execute(job)
    return run


def test_a_job_failing_on_its_input_is_reported_once(cluster, scene, tmp_path):
    """A job whose scene does not parse comes back with its error, is stored once and is
    never sent again; a runner that raises raises in the driver, after one try. Fails
    if either is retried (the runner's log would name the job twice) or the error is
    lost."""
    bad = tmp_path / "bad.xml"
    bad.write_text("<scene><sphere radius='-1'/></scene>")
    jobs = [*_jobs(scene, 1), Job(str(bad), scene_digest(bad), "path", spp=2)]
    calls = str(tmp_path / "calls")
    store = JobStore(tmp_path / "jobs")
    with RayExecutor(workers=2) as ex:
        assert run_jobs(jobs, store, _counting(calls), executor=ex) == 2
        failed = store.get(jobs[1])
        assert failed.error and "bad.xml" in failed.error
        assert sorted(Path(calls).read_text().split()) == sorted(j.key() for j in jobs)
        # A second run sends nothing: the failure is a finished job.
        assert run_jobs(jobs, store, _counting(calls), executor=ex) == 0
        with pytest.raises(ValueError, match="broken runner"):
            list(ex.map(_jobs(scene, 1, spp=2), _counting(calls + "2", "broken runner")))
    assert len(Path(calls + "2").read_text().split()) == 1


def test_the_command_line_starts_its_own_ray_and_matches_local(scene, tmp_path):
    """``rtref render --chunks 3 --cluster ray`` in a process without RAY_ADDRESS starts a
    Ray instance of its own, stops it, and writes the image and variance of the local
    chunked render, bit for bit. Fails if the chunks' seeds or merge depend on where
    they ran, or the command cannot start Ray."""
    from rtref.io import read_image

    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env["PYTHONPATH"] = str(ROOT / "src")
    out = {}
    for where in ("ray", "local"):
        out[where] = (tmp_path / f"{where}.exr", tmp_path / f"{where}-var.exr")
        r = subprocess.run([sys.executable, "-m", "rtref.cli", "render", str(scene),
                            "--integrator", "path", "--spp", "12", "--chunks", "3",
                            "--cluster", where, "-o", str(out[where][0]),
                            "--variance", str(out[where][1])],
                           env=env, stderr=subprocess.PIPE, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        assert f"in 3 chunks on {where}" in r.stderr
    for a, b in zip(out["ray"], out["local"], strict=True):
        assert np.array_equal(read_image(a), read_image(b))


@pytest.mark.parametrize("argv, message", [
    (["validate", "{scene}", "--cluster", "slurm"], "expected local, ray"),
    (["validate", "{scene}", "--cluster", "ray://nohost"], "ray://HOST:PORT"),
    (["validate", "--quick", "--cluster", "slurm"], "expected local, ray"),
    (["render", "{scene}", "--spp", "4", "--chunks", "5"], "--chunks 5: expected 1 to spp"),
    (["render", "{scene}", "--chunks", "2", "--cluster", "x"], "expected local, ray"),
])
def test_bad_cluster_arguments_exit_2(scene, tmp_path, capsys, argv, message):
    """Fails if a bad --cluster or --chunks is accepted or its message does not say what
    is expected."""
    argv = [a.replace("{scene}", str(scene)) for a in argv] + ["-o", str(tmp_path / "o.exr")]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o.exr").exists()


def test_list_scheduling_model():
    """Jobs 3, 3, 2, 2, 2 s with 0.5 s overhead each and 1 s compilation, in order on two
    workers: 3.5 | 3.5, then 2.5 each to the first free: 6 | 6, then 8.5; plus 1 s.
    Fails if the model schedules out of order, drops the overhead or the compilation."""
    times = [{"seconds": s, "compile_seconds": c, "executor": "ray",
              "job_wall_seconds": s + c + 0.5}
             for s, c in [(3, 1), (3, 0), (2, 0), (2, 0), (2, 0)]]
    m = scale_model(times, workers=(1, 2, 64))
    assert m["overhead"]["ray"]["seconds"] == pytest.approx(0.5)
    walls = {r["workers"]: r["wall_seconds"] for r in m["model"]}
    assert walls[1] == pytest.approx(1 + 14.5)
    assert walls[2] == pytest.approx(1 + 8.5)
    assert walls[64] == pytest.approx(1 + 3.5)


def test_local_executor_runs_in_order(scene):
    """The local executor yields every job once, in order, stamped as local. Fails if it
    reorders or drops a job."""
    jobs = _jobs(scene, 3)
    got = list(LocalExecutor().map(jobs, execute))
    assert [j.key() for j, _ in got] == [j.key() for j in jobs]
    assert all(r.machine["executor"] == "local" for _, r in got)
    assert [j.seed for j in chunk_jobs(str(scene), {}, "path", 8, 0, 1)] == [0]


def test_the_built_in_suite_on_ray_gives_the_local_verdicts(cluster, tmp_path):
    """``rtref validate --cluster ray``: the suite's renders run as jobs on the cluster's
    workers and the report says the same (every verdict and p-value) as a local run.
    Fails if a job ran in the driver (no worker recorded) or a worker's render differed."""
    from rtref.validation import run as report
    from rtref.validation.context import QUICK

    args = dict(sections=["closed_forms"], selection={
        "closed_forms": ("point-over-plane", "mirror-image"),
        "integrators": ("path", "whitted")})
    local = report.run(tmp_path / "local", QUICK, **args)
    on_ray = report.run(tmp_path / "ray", QUICK, cluster="ray", **args)
    assert on_ray["jobs"]["cluster"] == "ray" and on_ray["jobs"]["rendered"] > 0
    assert [(v["case"], v["integrator"], v["status"], v["p_value"])
            for v in on_ray["verdicts"]] == [
        (v["case"], v["integrator"], v["status"], v["p_value"]) for v in local["verdicts"]]
    jobs = list((tmp_path / "ray" / "jobs").iterdir())
    assert jobs and all(json.loads((j / "job.json").read_text())["machine"]["executor"]
                        == "ray" for j in jobs)
