"""Double precision through the one backend switch (rtref.core.backend, rtref.core.precision)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rtref
from rtref.core import precision
from rtref.robustness import analytic
from rtref.robustness.hard_cases import HARD_DIR, KAPPA_ULPS, TOL_ULPS, ULP32

ROOT = Path(__file__).resolve().parents[1]
SRC = str(ROOT / "src")


def _python(code: str, env_precision: str | None) -> str:
    env = dict(os.environ, PYTHONPATH=SRC)
    env.pop("RTREF_PRECISION", None)
    if env_precision:
        env["RTREF_PRECISION"] = env_precision
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True).stdout


def test_env_var_switches_every_type():
    code = ("import numpy; import rtref.core.backend as b; import rtref.materials.texture as t; "
            "tex = t.ImageTexture(numpy.ones((2, 2, 3))).tensor; "
            "print(b.PRECISION, b.Float.__name__, b.Array3f.__name__, b.Matrix3f.__name__, "
            "b.TensorXf.__name__, b.Texture2f.__name__, type(tex).__name__, "
            "b.NUMPY_FLOAT.__name__, b.ULP)")
    assert _python(code, "double").split() == [
        "double", "Float64", "Array3f64", "Matrix3f64", "TensorXf64", "Texture2f64",
        "TensorXf64", "float64", str(2.0**-53)]
    assert _python(code, None).split()[:3] == ["single", "Float", "Array3f"]


def test_bad_precision_is_a_scene_error():
    with pytest.raises(rtref.SceneError, match="precision"):
        rtref.render(rtref.load(HARD_DIR / "tangent.xml"), precision="quad")


def test_double_render_agrees_with_single():
    """Whitted, --aa none, the default scene (mirror, glass, Phong, CSG-free): float32
    and float64 images agree within the hard-case tolerance for kappa = 1 away from the
    flipped pixels (rtref.robustness.hard_cases.compare)."""
    from rtref.robustness.hard_cases import compare

    scene = rtref.load(ROOT / "scenes" / "default.xml")
    opts = dict(integrator="whitted", aa="none", width=64, height=48)
    single = rtref.render(scene, **opts)
    double = rtref.render(scene, precision="double", **opts)
    assert type(double).__name__ == "TensorXf64" and double.shape == (48, 64, 3)
    assert type(single).__name__ == "TensorXf"
    c = compare(np.asarray(single, np.float64), np.asarray(double),
                (TOL_ULPS + KAPPA_ULPS) * ULP32)
    assert c["ok"], c


def test_double_far_sphere_is_exact():
    """The unit sphere 10^4 away in float64 against the NumPy float64 reference: the
    only error left is float64 rounding amplified by 10^4 (<= 1e-10 of the peak)."""
    scene = rtref.load(HARD_DIR / "far-sphere.xml")
    img = np.asarray(rtref.render(scene, precision="double"))
    ref = analytic.lambert(scene, 48, 36)
    assert np.abs(img - ref).max() <= 1e-10 * ref.max()


def test_cli_precision_double(tmp_path):
    out = tmp_path / "t.exr"
    env = dict(os.environ, PYTHONPATH=SRC)
    env.pop("RTREF_PRECISION", None)
    p = subprocess.run([sys.executable, "-m", "rtref.cli", "render",
                        str(HARD_DIR / "inside-glass.xml"), "-o", str(out),
                        "--precision", "double", "--quiet"], env=env, capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    from rtref.io.images import read_image

    img = read_image(out)
    f0 = 0.04
    np.testing.assert_allclose(img, 2.25 * (1 - f0) * (1 + f0 + f0 * f0), rtol=1e-6)


def test_cli_in_process_after_a_single_render_uses_a_child(tmp_path):
    """A process that already loaded float32 renders --precision double in a child."""
    from rtref.cli import main

    rtref.render(rtref.load(HARD_DIR / "tangent.xml"))  # this process: single
    assert precision.loaded() == "single"
    out = tmp_path / "d.exr"
    assert main(["render", str(HARD_DIR / "tangent.xml"), "-o", str(out), "--precision",
                 "double", "--quiet"]) == 0
    assert out.exists()
