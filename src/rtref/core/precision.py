"""Single or double precision for a render: the one backend switch, decided per process.

:mod:`rtref.core.backend` binds ``Float``, ``Array3f``, ... to the 32- or 64-bit Dr.Jit types
when it is first imported (``RTREF_PRECISION``), and every module takes its types from it
at import time, so a process renders in one precision. ``rtref.render(scene,
precision="double")`` and ``rtref render --precision double`` therefore:

* set ``RTREF_PRECISION`` and render here when the backend is not loaded yet (a fresh
  process: the usual case for the command line and for scripts), or when it is already
  loaded in the precision asked for;
* otherwise render in a child process (``python -m rtref.core.precision``) with the variable
  set, and hand back its image as a tensor of the precision asked for. Slower (a new
  process compiles its kernels), but the result is the same computation a fresh process
  makes, which is what a reference mode must guarantee.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

PRECISIONS = ("single", "double")
ENV = "RTREF_PRECISION"


def check(precision: str | None) -> str | None:
    """``precision`` itself if it is ``None``, ``"single"`` or ``"double"``, else a
    :class:`~rtref.SceneError`."""
    from rtref.scene.errors import SceneError

    if precision is not None and precision not in PRECISIONS:
        raise SceneError(f"option precision: found {precision!r}, expected one of "
                         f"{', '.join(PRECISIONS)}")
    return precision


def loaded() -> str | None:
    """The precision of the backend this process has loaded, or None if none yet."""
    backend = sys.modules.get("rtref.core.backend")
    return getattr(backend, "PRECISION", None)


def select(precision: str | None) -> bool:
    """Make this process render in ``precision`` if it still can; whether it does.

    ``None`` means "whatever this process uses" (always True).
    """
    check(precision)
    if precision is None:
        return True
    have = loaded()
    if have is None:
        os.environ[ENV] = precision
        return True
    return have == precision


def child_env(precision: str) -> dict[str, str]:
    env = dict(os.environ)
    env[ENV] = precision
    # The child must import this same rtref (a worktree's src/ ahead of an installed one).
    src = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([src] + [p for p in [env.get("PYTHONPATH")] if p])
    return env


def call_in(precision: str, target: str, *args: Any) -> Any:
    """``module:function`` called with ``args`` in a process whose backend has
    ``precision``: this one where it can (:func:`select`), else a child process.

    Arguments and result travel by pickle. A :class:`SceneError` in the child is raised
    here with its message; any other failure is a ``RuntimeError`` carrying the child's
    stderr.
    """
    import importlib

    from rtref.scene.errors import SceneError

    if select(precision):
        module, name = target.split(":")
        return getattr(importlib.import_module(module), name)(*args)
    with tempfile.TemporaryDirectory(prefix="rtref-precision-") as tmp:
        job, out = Path(tmp) / "job.pickle", Path(tmp) / "out.pickle"
        job.write_bytes(pickle.dumps((target, args)))
        proc = subprocess.run([sys.executable, "-m", "rtref.core.precision", str(job), str(out)],
                              env=child_env(precision), capture_output=True, text=True)
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError(f"rtref: {target} in a {precision}-precision child process "
                               f"failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
        kind, value = pickle.loads(out.read_bytes())
    if kind == "error":
        raise SceneError(value)
    return value


def render_numpy(scene, options: dict[str, Any]):
    """``rtref.render`` as a NumPy array (what a child process hands back).

    The child's backend already has its precision, so this is the render itself, not
    ``rtref.render`` (the public API calls into this module, not the other way round).
    """
    import numpy as np

    from rtref.rendering.render import render_result

    return np.asarray(render_result(scene, **options).film.image)


def render_in_child(scene, precision: str, options: dict[str, Any]):
    """``rtref.render(scene, **options)`` computed by a child process in ``precision``;
    a Dr.Jit tensor of that precision ((H, W, 3))."""
    import drjit.auto.ad as ad
    import numpy as np

    image = call_in(precision, "rtref.core.precision:render_numpy", scene, options)
    tensor = ad.TensorXf64 if precision == "double" else ad.TensorXf
    return tensor(np.ascontiguousarray(image))


def _child(job: str, out: str) -> int:
    """Entry point of the child process: call the pickled target, pickle its result."""
    import importlib

    from rtref.core import llvm
    from rtref.scene.errors import SceneError

    # Choose libLLVM before the target's imports load drjit.
    llvm.configure()

    target, args = pickle.loads(Path(job).read_bytes())
    module, name = target.split(":")
    try:
        result = ("value", getattr(importlib.import_module(module), name)(*args))
    except SceneError as e:
        result = ("error", str(e))
    Path(out).write_bytes(pickle.dumps(result))
    return 0


if __name__ == "__main__":  # pragma: no cover - run by call_in
    sys.exit(_child(*sys.argv[1:3]))
