"""``rtref compare`` on real renders: verdicts, exit codes, outputs, bad input.

The verdicts below are statistical (the verdict's false-positive rate is alpha = 0.01,
so ``test_same_scene_different_seeds`` would fail for about 1 seed pair in 100; the
seeds are fixed, so a run is reproducible). The brighter light is 5 %: the lamp's own
pixels differ exactly (zero variance on both sides) and the lit walls add up in the
tile tests.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rtref.cli import main
from rtref.io import read_image, write_image

SCENES = Path(__file__).parent.parent / "scenes"
LAMP = '<emission r="10" g="9" b="7.5"/>'
LAMP_5PC = '<emission r="10.5" g="9.45" b="7.875"/>'
SIZE = ["--width", "32", "--height", "24", "--spp", "16", "--quiet"]


def _render(scene: Path, seed: int, out: Path, variance: bool = True) -> Path:
    args = ["render", str(scene), "-o", str(out), "--seed", str(seed), *SIZE]
    if variance:
        args += ["--variance", str(out.with_name(out.stem + "-var.exr"))]
    assert main(args) == 0
    return out


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    d = tmp_path_factory.mktemp("renders")
    text = (SCENES / "cornell-diffuse.xml").read_text()
    assert LAMP in text
    base, bright = d / "base.xml", d / "bright.xml"
    base.write_text(text)
    bright.write_text(text.replace(LAMP, LAMP_5PC))
    r = {"a": _render(base, 1, d / "a.exr"), "b": _render(base, 2, d / "b.exr"),
         "bright": _render(bright, 3, d / "bright.exr")}
    for name, scene, seeds in (("fa", base, range(10, 14)), ("fb", base, range(20, 24)),
                               ("fbright", bright, range(30, 34))):
        (d / name).mkdir()
        for s in seeds:
            _render(scene, s, d / name / f"r{s}.exr")  # their -var.exr files are skipped
        r[name] = d / name
    return r


def _var(p: Path) -> str:
    return str(p.with_name(p.stem + "-var.exr"))


def test_same_scene_different_seeds(renders, tmp_path, capsys):
    a, b = renders["a"], renders["b"]
    emap, js = tmp_path / "err.exr", tmp_path / "s.json"
    rc = main(["compare", str(a), str(b), "--test-var", _var(a), "--ref-var", _var(b),
               "--test-n", "16", "--ref-n", "16", "-o", str(emap), "--json", str(js)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "verdict: same" in out and "p-value:" in out and "test: Welch" in out
    z = read_image(emap)
    assert z.shape == (24, 32, 3) and np.isfinite(z).all()
    summary = json.loads(js.read_text())
    assert summary["verdict"] == "same" and summary["p_value"] > 0.01
    assert set(summary["metrics"]) >= {"relmse", "smape", "flip", "ciede2000"}
    assert summary["test_input"]["n"] == 16


def test_brighter_light_is_different(renders, tmp_path, capsys):
    a, bright = renders["a"], renders["bright"]
    emap = tmp_path / "err.png"
    rc = main(["compare", str(bright), str(a), "--test-var", _var(bright), "--ref-var",
               _var(a), "-o", str(emap)])
    out = capsys.readouterr().out
    assert rc == 3, out
    assert "verdict: different" in out
    png = read_image(emap)
    assert png.shape == (24, 32, 3)
    assert png[..., 0].max() > 0.9  # the test is brighter: red somewhere


def test_default_error_map_beside_test(renders, capsys):
    a, b = renders["a"], renders["b"]
    expected = a.with_name("a-error.exr")
    try:
        assert main(["compare", str(a), str(b), "--test-var", _var(a), "--ref-var",
                     _var(b), "--no-metrics"]) == 0
        assert expected.exists()
        assert f"error map: {expected}" in capsys.readouterr().out
    finally:
        expected.unlink(missing_ok=True)


def test_folders_of_renders(renders, tmp_path, capsys):
    emap = tmp_path / "e.exr"
    assert main(["compare", str(renders["fa"]), str(renders["fb"]), "-o", str(emap)]) == 0
    assert "TEST folder n=4, REF folder n=4" in capsys.readouterr().out
    assert main(["compare", str(renders["fbright"]), str(renders["fa"]), "-o",
                 str(emap)]) == 3
    # A folder against an EXR with its variance.
    b = renders["b"]
    assert main(["compare", str(renders["fa"]), str(b), "--ref-var", _var(b),
                 "--ref-n", "16", "-o", str(emap)]) == 0


def test_exit_status_from_the_command_line(renders, tmp_path):
    # The real process: exit 3 for "different".
    a, bright = renders["a"], renders["bright"]
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parent.parent / "src"))
    proc = subprocess.run(
        [sys.executable, "-m", "rtref.cli", "compare", str(bright), str(a), "--test-var",
         _var(bright), "--ref-var", _var(a), "-o", str(tmp_path / "e.exr"),
         "--no-metrics"], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert proc.stdout.startswith("verdict: different")


@pytest.mark.parametrize("case", ["missing", "no-var", "shape", "var-shape", "png",
                                  "folder-var", "folder-one", "alpha", "map-suffix"])
def test_bad_input_exits_2_and_writes_nothing(renders, tmp_path, capsys, case):
    a, b = renders["a"], renders["b"]
    emap = tmp_path / "e.exr"
    small = tmp_path / "small.exr"
    write_image(small, np.zeros((12, 16, 3), np.float32))
    args = {
        "missing": [str(tmp_path / "nope.exr"), str(b), "--test-var", _var(a),
                    "--ref-var", _var(b)],
        "no-var": [str(a), str(b), "--ref-var", _var(b)],
        "shape": [str(small), str(b), "--test-var", str(small), "--ref-var", _var(b)],
        "var-shape": [str(a), str(b), "--test-var", str(small), "--ref-var", _var(b)],
        "png": [str(tmp_path / "x.png"), str(b), "--test-var", _var(a), "--ref-var",
                _var(b)],
        "folder-var": [str(renders["fa"]), str(b), "--test-var", _var(a), "--ref-var",
                       _var(b)],
        "folder-one": [str(tmp_path / "one"), str(b), "--ref-var", _var(b)],
        "alpha": [str(a), str(b), "--test-var", _var(a), "--ref-var", _var(b),
                  "--alpha", "1.5"],
        "map-suffix": [str(a), str(b), "--test-var", _var(a), "--ref-var", _var(b),
                       "-o", str(tmp_path / "e.tif")],
    }[case]
    if case == "png":
        write_image(tmp_path / "x.png", np.zeros((24, 32, 3), np.float32))
    if case == "folder-one":
        (tmp_path / "one").mkdir()
        write_image(tmp_path / "one" / "r.exr", np.zeros((24, 32, 3), np.float32))
    if "-o" not in args:
        args += ["-o", str(emap)]
    rc = main(["compare", *args])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("rtref: error:") and len(err) > 30
    assert not emap.exists() and not (tmp_path / "e.tif").exists()
    assert not a.with_name("a-error.exr").exists()


def test_validate_is_a_command():
    with pytest.raises(SystemExit) as e:
        main(["validate", "--help"])
    assert e.value.code == 0


def test_a_variance_file_gives_its_degrees_of_freedom(tmp_path):
    """The dof recorded in a variance EXR (rtref render --variance) replace n - 1;
    a file without them keeps n - 1."""
    from rtref.io import VARIANCE_DOF, write_exr
    from rtref.validation.compare import load_estimate

    mean = np.full((4, 5, 3), 0.5)
    write_exr(tmp_path / "m.exr", mean)
    write_exr(tmp_path / "v.exr", np.full_like(mean, 1e-3), {VARIANCE_DOF: 5.5})
    write_exr(tmp_path / "w.exr", np.full_like(mean, 1e-3))
    est, _ = load_estimate(tmp_path / "m.exr", tmp_path / "v.exr", 16, "TEST")
    assert est.dof == 5.5 and est.n == 16
    est, _ = load_estimate(tmp_path / "m.exr", tmp_path / "w.exr", 16, "TEST")
    assert est.dof == 15
