"""The integrator registry: adding an integrator is one new file plus its registry entry.

The test copies rtref's sources, adds a small integrator (the diffuse albedo at the first
hit) in one new module and one line of ``integrators/registry.py``, and renders with it
through the command line (whose ``--integrator`` choices, the scene format's
``integrator`` attribute and the Python API must all accept it without any other edit).
The same command on the unmodified sources must fail: that is what the test guards.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

import rtref
from rtref.integrators import registry

SRC = Path(rtref.__file__).resolve().parent

ALBEDO = '''"""The diffuse albedo at the first hit: a new integrator in one file."""

from rtref.core.backend import dr
from rtref.integrators.base import Integrator


class Albedo(Integrator):
    name = "albedo"
    deterministic = True

    @staticmethod
    def estimates(types) -> list[str]:
        return []

    def sample(self, scene, ray, sampler, active):
        hit = scene.geometry.intersect(ray, active)
        m = scene.materials.at(hit.material, hit.valid, scene.effects)
        return dr.select(hit.valid, m.color * m.kd, 0.0)
'''

SCENE = """<scene>
  <camera fov="30"/>
  <render integrator="albedo" width="8" height="6" spp="1"/>
  <sphere radius="10">
    <surface specularamount="0.25"><color r="0.2" g="0.4" b="0.6"/></surface>
  </sphere>
</scene>
"""

RUN = """
import sys
import numpy as np
import rtref
from rtref.cli import main
status = main(["render", sys.argv[1], "-o", sys.argv[2], "--quiet"])
if status == 0:
    image = rtref.render(rtref.load(sys.argv[1]), integrator="albedo")
    np.save(sys.argv[3], np.asarray(image))
sys.exit(status)
"""


def _run(src_root: Path, tmp: Path):
    scene = tmp / "sphere.xml"
    scene.write_text(SCENE)
    env = dict(os.environ, PYTHONPATH=str(src_root))
    return subprocess.run([sys.executable, "-c", RUN, str(scene), str(tmp / "out.exr"),
                           str(tmp / "api.npy")], env=env, capture_output=True, text=True,
                          timeout=600)


def test_an_integrator_is_one_file_and_one_registry_line(tmp_path):
    root = tmp_path / "src"
    shutil.copytree(SRC, root / "rtref", ignore=shutil.ignore_patterns("__pycache__"))
    (root / "rtref/integrators/albedo.py").write_text(ALBEDO)
    reg = root / "rtref/integrators/registry.py"
    text, n = re.subn(r"(ENTRIES = \{\n(?:    .*\n)*?)\}",
                      r'\1    "albedo": "rtref.integrators.albedo:Albedo",\n}', reg.read_text())
    assert n == 1
    reg.write_text(text)

    done = _run(root, tmp_path)
    assert done.returncode == 0, done.stderr
    from rtref.io import read_image

    # k_d = 1 - k_s = 0.75 of the colour, in every pixel (the camera is inside the sphere).
    expected = 0.75 * np.array([0.2, 0.4, 0.6], np.float32)
    for image in (read_image(tmp_path / "out.exr"), np.load(tmp_path / "api.npy")):
        assert image.shape == (6, 8, 3)
        np.testing.assert_allclose(image, np.broadcast_to(expected, image.shape), rtol=1e-6)


def test_the_unregistered_integrator_is_refused(tmp_path):
    """The control: without the registry line the scene names an unknown integrator."""
    assert "albedo" not in registry.NAMES
    done = _run(SRC.parent, tmp_path)
    assert done.returncode == 2
    assert "albedo" in done.stderr and "whitted" in done.stderr
