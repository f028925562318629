"""Test configuration: rtref first, then a check that every hard dependency imports.

rtref's tests compare against Mitsuba, write EXR files, mesh CSG and measure colour
differences, so a missing or broken dependency is a broken install, not a reason to
skip: the session stops before collecting anything, saying which package failed and how
to install it. (Skipping would turn a broken install into a green run.) A test that
does not apply somewhere skips with ``pytest.skip`` and says why.
"""

import importlib
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

# rtref chooses a working libLLVM when imported; it must come before any drjit import.
import rtref  # noqa: E402, F401

# Import name -> the requirement in pyproject.toml's [project] dependencies.
HARD_DEPENDENCIES = {
    "drjit": "drjit==1.5.0",
    "rtref.core.backend": "drjit==1.5.0 with a usable libLLVM (karellen-llvm-core>=16)",
    "mitsuba": "mitsuba==3.9.1",
    "OpenEXR": "OpenEXR>=3.2",
    "colour": "colour-science>=0.4.4",
    "manifold3d": "manifold3d>=3.5",
    "numpy": "numpy>=1.26",
    "PIL": "pillow>=10",
    "scipy": "scipy>=1.11",
    "flip_evaluator": "flip-evaluator>=1.5",
    "tqdm": "tqdm>=4.66",
    "matplotlib": "matplotlib>=3.8",
    "trimesh": "trimesh>=4.5,<6",
    "ray": "ray[client]>=2.9 (the cluster extra, which the test extra includes)",
}

INSTALL = "pip install -e '.[test]' (from the repository root; see pyproject.toml)"


def broken_dependencies() -> list[str]:
    """One line per hard dependency that does not import, with the error it raised."""
    broken = []
    for module, requirement in HARD_DEPENDENCIES.items():
        try:
            importlib.import_module(module)
        except Exception as error:  # ImportError, or a native library that fails to load
            broken.append(f"  {module} ({requirement}): {type(error).__name__}: {error}")
    return broken


def pytest_configure(config):
    broken = broken_dependencies()
    if broken:
        raise pytest.UsageError(
            "rtref's tests need every dependency in pyproject.toml, and these do not "
            "import:\n" + "\n".join(broken) + f"\nInstall them: {INSTALL}")
