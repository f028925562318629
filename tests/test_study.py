"""``rtref validate SCENE...``: jobs that survive an interrupted run, reports that compare
with themselves as unchanged and with a changed renderer as changed, and bad input
refused before any work (shared/spec/interfaces.md)."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import STUDY_ARGS as ARGS
from helpers import STUDY_SCENE as SCENE
from rtref.cli import main
from rtref.cli.parser import build_parser
from rtref.study import changes as ch
from rtref.study.execute import execute, planned_spp
from rtref.study.jobs import Job, JobResult, JobStore
from rtref.study.run import main as study_main

ROOT = Path(__file__).parent.parent


@pytest.fixture
def scene(tmp_path):
    p = tmp_path / "s.xml"
    p.write_text(SCENE)
    return p


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT / "src")}


def test_an_interrupted_run_resumes_without_redoing_finished_jobs(scene, tmp_path):
    """Ctrl-C (SIGINT) mid-run exits 130 and keeps the finished jobs; a run killed
    outright (SIGKILL) leaves at most work in progress, which is not an entry; the next
    run renders only what is missing. Fails if a finished job is rendered again (its
    entry's file would be rewritten), if an interrupted job leaves an entry, or if the
    resumed report differs from one run straight through."""
    out = tmp_path / "r"
    # Enough work (four budgets, four seeds, 64 x 48) that the signals land mid-run: at
    # 16 x 12 with two seeds, a warm run's jobs all finished between two looks at the
    # store.
    cmd = [sys.executable, "-m", "rtref.cli", "validate", str(scene), *ARGS,
           "--spp", "1,2,4,8", "--seeds", "4", "--width", "64", "--height", "48",
           "-o", str(out)]
    jobs = out / "jobs"

    def start_and_stop(sig, after: int):
        # SIGINT at its default in the child: Python installs no Ctrl-C handler where it
        # starts with SIGINT ignored, which a test run can inherit (it did, in a fresh
        # clone's full suite: the run went on to the end).
        p = subprocess.Popen(cmd, env=_env(), stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        t0 = time.monotonic()
        while time.monotonic() - t0 < 300:
            if jobs.is_dir() and len(JobStore(jobs).entries()) >= after:
                break
            if p.poll() is not None:
                break
            time.sleep(0.05)
        p.send_signal(sig)
        _, err = p.communicate(timeout=120)
        return p.returncode, err

    rc, err = start_and_stop(signal.SIGINT, 3)
    assert rc == 130, err
    assert "interrupted" in err and not (out / "summary.json").exists()
    rc, _ = start_and_stop(signal.SIGKILL, len(JobStore(jobs).entries()) + 2)
    assert rc == -signal.SIGKILL
    store = JobStore(jobs)
    kept = {name: (jobs / name / "job.json").stat().st_mtime_ns for name in store.entries()}
    assert len(kept) >= 5
    for name in kept:  # every entry is a whole job
        assert json.loads((jobs / name / "job.json").read_text())["key"] == name
    r = subprocess.run(cmd, env=_env(), stderr=subprocess.PIPE, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert f"{len(kept)} finished before" in r.stderr
    for name, mtime in kept.items():
        assert (jobs / name / "job.json").stat().st_mtime_ns == mtime, name
    assert not [p for p in jobs.iterdir() if p.name.startswith(".")]
    # A third run redoes nothing at all.
    r = subprocess.run(cmd, env=_env(), stderr=subprocess.PIPE, text=True, timeout=600)
    assert r.returncode == 0 and " 0 to run" in r.stderr, r.stderr
    # The same numbers as a run straight through (renders are deterministic per seed).
    fresh = tmp_path / "fresh"
    r = subprocess.run([*cmd[:-1], str(fresh)], env=_env(), stderr=subprocess.PIPE,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    a = json.loads((out / "summary.json").read_text())
    b = json.loads((fresh / "summary.json").read_text())
    assert [x["relmse"] for x in a["runs"]] == [x["relmse"] for x in b["runs"]]
    assert [v["status"] for v in a["verdicts"]] == [v["status"] for v in b["verdicts"]]


def _args(*argv):
    return build_parser().parse_args(["validate", *argv])


def _brighter(gain):
    """The job runner with rtref's images ``gain`` times too bright: a changed renderer."""
    def run(job):
        r = execute(job)
        if job.renderer == "rtref" and r.error is None:
            r.mean = r.mean * gain
            r.variance = r.variance * gain**2
        return r
    return run


def test_summary_baseline_and_a_changed_renderer(scene, tmp_path, capsys):
    """The report's ``runs`` have the keys the interface names; a report compared with
    itself marks nothing (exit 0, ``changes.json`` empty); a renderer whose images are 5 %
    too bright (the verdict's power at this budget is about 2 %) fails its verdict and is
    marked: ``verdict`` and ``error`` entries for ``path``, none for Mitsuba's, exit 3."""
    a = tmp_path / "a"
    assert study_main(_args(str(scene), *ARGS, "-o", str(a))) == 0
    s = json.loads((a / "summary.json").read_text())
    assert s["schema"] == "rtref-study/1" and s["passed"]
    assert len(s["runs"]) == 2 * 2 * 2
    for r in s["runs"]:
        assert {"scene", "integrator", "spp", "seed", "seconds", "compile_seconds", "relmse",
                "relmse_trimmed", "mape", "flip"} <= set(r)
        assert r["scene"] == str(scene) and isinstance(r["spp"], int) and "budget" not in r
    assert {r["integrator"] for r in s["runs"]} == {"path", "mitsuba:path"}
    assert s["reference"]["spec"] == "mitsuba:path@256"
    assert {v["integrator"]: v["status"] for v in s["verdicts"]} == {
        "path": "pass", "mitsuba:path": "pass"}
    power = {v["integrator"]: v["measured"]["power_80"]["image"] for v in s["verdicts"]}
    assert power["path"] < 0.05
    assert (a / "index.html").is_file() and list((a / "img").glob("*.png"))

    # The report against itself: nothing rendered again, nothing changed.
    assert study_main(_args(str(scene), *ARGS, "-o", str(a), "--baseline", str(a))) == 0
    assert json.loads((a / "changes.json").read_text()) == []
    assert " 0 to run" in capsys.readouterr().err

    b = tmp_path / "b"
    rc = study_main(_args(str(scene), *ARGS, "-o", str(b), "--baseline", str(a)),
                    execute=_brighter(1.05))
    assert rc == 3
    found = json.loads((b / "changes.json").read_text())
    verdicts = [e for e in found if e["kind"] == "verdict"]
    assert [(e["integrator"], e["before"], e["after"]) for e in verdicts] == [
        ("path", "pass", "fail")]
    errors = [e for e in found if e["kind"] == "error"]
    assert errors and {e["integrator"] for e in errors} == {"path"}
    assert all({"scene", "integrator", "spp", "seed", "before", "after", "why"} <= set(e)
               for e in errors)


@pytest.mark.parametrize("argv, message", [
    (["--integrators", "pathh"], "unknown integrator 'pathh'"),
    (["--spp", "4", "--budgets", "2s"], "give one of them"),
    (["--spp", "0"], "not a positive integer"),
    (["--budgets", "fast"], "not a wall time"),
    (["--reference", "ref.exr"], "needs --reference-var"),
    (["--reference", "mitsuba:path"], "expected mitsuba:NAME@SPP"),
    (["--seeds", "0"], "expected a positive integer"),
    (["--baseline", "nowhere"], "cannot read"),
    (["--cluster", "slurm"], "expected local, ray"),
])
def test_bad_arguments_exit_2_and_write_nothing(scene, tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert main(["validate", str(scene), *argv, "-o", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_bad_scenes_exit_2(tmp_path, capsys):
    mi_file = tmp_path / "m.xml"
    mi_file.write_text('<scene version="3.0.0"><integrator type="path"/></scene>')
    assert main(["validate", str(mi_file), "-o", str(tmp_path / "o")]) == 2
    assert "no <sensor>" in capsys.readouterr().err  # read, and refused for what it lacks
    assert main(["validate", str(tmp_path / "none.xml"), "-o", str(tmp_path / "o")]) == 2
    assert "no such scene file" in capsys.readouterr().err
    # Study options without a scene are not silently ignored by the built-in suite.
    assert main(["validate", "--spp", "4", "-o", str(tmp_path / "o")]) == 2
    assert "give SCENE" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_mitsuba_scene_reads_a_shared_folder_only_when_allowed(tmp_path, capsys):
    """Mitsuba scenes often read a ``../common`` folder. What would make it fail: the flag
    not reaching the plan's load (exit 2 with it too), or not reaching the jobs, which load
    the scene again (every job an error)."""
    inner = tmp_path / "scene"
    inner.mkdir()
    (tmp_path / "box.obj").write_text((ROOT / "scenes" / "mitsuba" / "box.obj").read_text())
    (inner / "s.xml").write_text("""<scene version="3.0.0">
        <shape type="obj"><string name="filename" value="../box.obj"/></shape>
        <emitter type="constant"/>
        <sensor type="perspective"><transform name="to_world"><lookat origin="0, 0, 4"
        target="0, 0, 0" up="0, 1, 0"/></transform><film type="hdrfilm">
        <integer name="width" value="6"/><integer name="height" value="4"/></film></sensor>
        </scene>""")
    argv = ["validate", str(inner / "s.xml"), "--integrators", "path,mitsuba:path",
            "--spp", "2", "-o"]
    assert main([*argv, str(tmp_path / "refused")]) == 2
    assert "allow_outside_paths" in capsys.readouterr().err
    assert not (tmp_path / "refused").exists()
    assert main([*argv, str(tmp_path / "o"), "--allow-outside-paths"]) in (0, 3)
    runs = json.loads((tmp_path / "o" / "summary.json").read_text())["runs"]
    assert {r["integrator"] for r in runs} == {"path", "mitsuba:path"}
    assert all(r.get("relmse") is not None for r in runs), runs


def _job(**kw):
    return Job(**{"scene": "s.xml", "scene_digest": "d", "integrator": "path",
                  "options": (("width", 4),), "spp": 2, **kw})


def _result(value=1.0):
    return JobResult(np.full((3, 4, 3), value, np.float32), np.full((3, 4, 3), 0.01),
                     2, 0.5, 0.1, 1.0)


def test_job_store_entries_are_atomic(tmp_path, monkeypatch):
    """A job's entry appears whole or not at all: a failure while writing leaves no entry
    and no litter; a second result for a finished job is not stored twice; the key
    changes with anything that changes the image, and not with the job's role."""
    store = JobStore(tmp_path / "jobs")
    job = _job()
    monkeypatch.setattr(np, "savez", lambda *a, **k: (_ for _ in ()).throw(OSError("full")))
    with pytest.raises(OSError):
        store.put(job, _result())
    monkeypatch.undo()
    assert store.entries() == [] and not list(store.folder.iterdir())
    store.put(job, _result(1.0))
    store.put(job, _result(2.0))
    assert store.entries() == [job.key()]
    assert float(store.get(job).mean[0, 0, 0]) == 1.0
    assert store.get(_job(seed=1)) is None
    (store.folder / ".in-progress").mkdir()
    (store.folder / "x.tmp").mkdir()
    assert store.entries() == [job.key()]
    keys = {_job().key(), _job(seed=1).key(), _job(spp=4).key(), _job(version="v2").key(),
            _job(scene_digest="e").key(), _job(options=(("width", 8),)).key(),
            _job(integrator="mitsuba:path").key()}
    assert len(keys) == 7 and _job(role="reference").key() == _job().key()


def test_a_time_budget_becomes_the_samples_that_fill_it():
    """Probes at 1, 2, 4, ... spp until the samples' cost shows (module docstring) fit
    ``execution = a + b spp``; the job renders ``(T - a) / b``. Fails if the fixed cost
    (a photon map) were charged per sample, or a probe dominated by it (1 spp) set the
    cost per sample."""
    class T:
        def __init__(self, s):
            self.execute = s

    calls = []

    def run(n, seed):
        calls.append((n, seed))
        return T(0.3 + 0.01 * n)

    assert planned_spp(run, 2.3, 0) == 200
    # Stopped by an eighth of the budget: the fixed cost is most of every probe.
    assert [n for n, _ in calls] == [1, 1, 2, 2] and len({s for _, s in calls}) == 4
    calls.clear()
    assert planned_spp(run, 30.0, 0) == 2970
    assert [n for n, _ in calls] == [2**i for i in range(9) for _ in range(2)]
    assert planned_spp(lambda n, s: T(1e-4 * n), 1.0, 0) == 10_000
    assert planned_spp(run, 0.1, 0) == 1


def test_changes_mark_what_moved_beyond_noise():
    run = {"scene": "s", "integrator": "path", "spp": 4, "seed": 0, "seconds": 1.0,
           "relmse": 0.1, "relmse_se": 0.001, "mape": 0.2, "mape_se": 0.01}
    before = {"verdicts": [{"section": "study", "case": "s", "integrator": "path",
                            "status": "pass", "claim": "c", "p_value": 0.5}], "runs": [run]}
    assert ch.changes(before, before) == []
    within = {**before, "runs": [{**run, "relmse": 0.1 + 3 * 0.001 * 2**0.5,
                                  "seconds": 1.4}]}
    assert ch.changes(before, within) == []
    moved = {**before, "runs": [{**run, "relmse": 0.1 + 5 * 0.001 * 2**0.5,
                                 "seconds": 2.0}]}
    kinds = [(e["kind"], e.get("metric")) for e in ch.changes(before, moved)]
    assert kinds == [("error", "relmse"), ("timing", None)]
    failed = {**before, "verdicts": [{**before["verdicts"][0], "status": "fail"}]}
    (e,) = ch.changes(before, failed)
    assert (e["kind"], e["before"], e["after"]) == ("verdict", "pass", "fail")


def test_the_default_reference_has_the_scenes_caustics(tmp_path):
    """On a scene with a point light and a mirror (caustics a path tracer cannot find)
    the default reference is not Mitsuba's path, and the path tracers are judged against
    Mitsuba's path (which misses the same paths), Whitted against rtref's path tracer on
    Whitted's paths."""
    from rtref.study.plan import Study, plan

    shutil.copy(ROOT / "scenes" / "2-mirror.xml", tmp_path / "m.xml")
    p = plan(Study([str(tmp_path / "m.xml")], ["path", "whitted", "photon"], [4]))
    sp = p.scenes[0]
    assert sp.reference_kind in ("ptracer", "spheres"), sp.reference_why
    assert set(sp.verdict_refs) == {"path", "whitted"}
    assert sp.verdict_refs["path"][0][0].integrator == "mitsuba:path"
    assert dict(sp.verdict_refs["whitted"][0][0].options)["subset"] == "whitted"
    budgets, per_seed = sp.bias["photon"]
    assert budgets[1] == 4 * budgets[0] and len(per_seed) == 1


def test_a_light_path_class_is_compared_apart(scene, tmp_path):
    """``--paths`` adds the class's own comparison: rtref's integrators on those paths
    against rtref's path tracer on them (Mitsuba cannot restrict its paths, and is left
    out with a warning); its runs carry ``paths``. The direct light alone (``L D E``) of
    the scene is a fraction of the image, so a class run measured against the whole
    image's reference would fail: fails if the class's reference were the full one."""
    out = tmp_path / "c"
    rc = study_main(_args(str(scene), "--integrators", "path,mitsuba:path", "--spp", "4",
                          "--seeds", "1", "--reference", "mitsuba:path@256",
                          "--paths", "L D E", "-o", str(out)))
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    cls = [r for r in s["runs"] if r.get("paths") == "L D E"]
    assert [r["integrator"] for r in cls] == ["path"]
    label = f"{scene} [paths L D E]"
    assert s["reference"]["scenes"][label]["kind"] == "rtref path"
    assert "Mitsuba renders no light path" in s["warnings"][label][0]
    by = {(v["case"], v["integrator"]): v["status"] for v in s["verdicts"]}
    assert by[(label, "path")] == "pass" and by[(str(scene), "path")] == "pass"
    whole = next(r for r in s["runs"] if r["integrator"] == "path" and "paths" not in r)
    assert cls[0]["relmse"] < whole["relmse"]


def test_a_bad_light_path_expression_is_refused(scene, tmp_path, capsys):
    assert main(["validate", str(scene), "--paths", "L (D E", "-o", str(tmp_path / "o")]) == 2
    assert "--paths: light path expression 'L (D E'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_killed_writers_work_in_progress_is_swept(tmp_path):
    """A process killed while storing a job leaves ``.KEY.PID.XXXX``; the next run's
    store removes it, and leaves a live writer's alone. Fails if a dead writer's
    folder stayed, or a live one's were removed."""
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    store = JobStore(tmp_path / "jobs")
    store.put(_job(), _result())
    stale = store.folder / f".{_job(seed=1).key()}.{dead.pid}.abcd1234"
    live = store.folder / f".{_job(seed=2).key()}.{os.getpid()}.efgh5678"
    stale.mkdir()
    live.mkdir()
    assert store.sweep() == 1
    assert not stale.exists() and live.exists()
    assert store.entries() == [_job().key()]


def test_a_scene_digest_skips_quoted_values_that_cannot_be_file_names(tmp_path):
    """A Mitsuba file's sampled spectrum is a quoted list with dots in it, longer than a
    file name may be. What would make it fail: the digest asking the file system about
    it (OSError: file name too long, and `rtref validate` stops)."""
    from rtref.study.jobs import scene_digest

    curve = ", ".join(f"{400 + 4 * i}:0.{i:03d}" for i in range(80))
    (tmp_path / "tex.png").write_bytes(b"one")
    p = tmp_path / "s.xml"
    p.write_text(f'<scene version="3.0.0"><spectrum name="r" value="{curve}"/>'
                 '<string name="filename" value="tex.png"/></scene>')
    a = scene_digest(p)
    (tmp_path / "tex.png").write_bytes(b"two")
    assert scene_digest(p) != a  # the named file still counts


def test_a_scene_digest_follows_includes_and_mitsubas_path_folders(tmp_path):
    """Mitsuba's files share data through ``<path value="../common"/>`` and include each
    other: a mesh named inside an included file and found in a ``<path>`` folder is
    part of the scene. What would make it fail: names looked up beside the scene file
    only (the mesh's change kept the old digest, and a study reused stale renders)."""
    from rtref.study.jobs import scene_digest

    common = tmp_path / "common"
    (common / "meshes").mkdir(parents=True)
    mesh = common / "meshes" / "m.ply"
    mesh.write_bytes(b"one")
    scenes = tmp_path / "scenes"
    (scenes / "include").mkdir(parents=True)
    (scenes / "include" / "part.xml").write_text(
        '<scene version="3.0.0"><shape type="ply"><string name="filename" '
        'value="meshes/m.ply"/></shape></scene>')
    p = scenes / "s.xml"
    p.write_text('<scene version="3.0.0"><path value="../common"/>'
                 '<include filename="include/part.xml"/></scene>')
    a = scene_digest(p)
    mesh.write_bytes(b"two")
    b = scene_digest(p)
    assert b != a
    (scenes / "include" / "part.xml").write_text(
        '<scene version="3.0.0"><shape type="ply"><string name="filename" '
        'value="meshes/m.ply"/><boolean name="face_normals" value="true"/></shape></scene>')
    assert scene_digest(p) != b  # the included file itself counts too
