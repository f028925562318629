"""A step that repeats with new values, frozen: Dr.Jit's ``dr.freeze`` records the
kernels of its first call and replays them on later calls, without running its Python
again (:mod:`rtref.rendering.film`'s passes).

What a recording needs, and Dr.Jit 1.5 does not check for itself:

- Every Dr.Jit array the step reads must be an input. The step's arguments are; the
  scene's and the estimator's arrays are found by walking the objects it closes over
  (:func:`jit_values`) and passed as extra state.
- Nothing the step is keyed on may change between calls except its inputs' values. A
  Python ``int`` argument did not always key a new recording (a film's last pass of 2
  samples replayed the recording of 3), so each key ``k`` gets a frozen function of its
  own.
- No host callback may run while it records. Freeing an array mapped from NumPy runs
  one, and Python's cyclic garbage collector, run by chance inside a recording, freed an
  earlier render's arrays there and aborted the process; so the collector is off during
  a call (:func:`no_collection`).
- An empty array (variable 0) among the inputs aborts the process; such arrays are left
  out.

Where Dr.Jit refuses a recording anyway (an array the walk cannot reach, such as one
bound in a ``functools.partial``), the step warns once and runs traced from then on:
the same values, without the saving. Where a recording fails in a way Dr.Jit does not
refuse (an abort), ``RTREF_FREEZE=0`` in the environment turns freezing off
(:func:`enabled`): every pass is traced, with the same images.
"""

from __future__ import annotations

import gc
import inspect
import os
import warnings
from collections.abc import Callable
from contextlib import contextmanager

import numpy as np

from rtref.core.backend import dr

__all__ = ["FrozenSteps", "enabled", "jit_values", "no_collection"]


def enabled() -> bool:
    """Whether passes may be frozen: not where ``RTREF_FREEZE`` is ``0`` (read at each
    render, so that a process can turn it off for the renders that follow)."""
    return os.environ.get("RTREF_FREEZE", "1").strip() != "0"


class FrozenSteps:
    """``steps(k, *args)``: ``step(k, *args)`` frozen once per key ``k`` (a Python value
    the step's structure depends on, such as a pass's sample count); ``args`` are the
    Dr.Jit values that change between calls. ``roots``: the objects ``step`` reads
    Dr.Jit arrays from (the scene, the estimator)."""

    def __init__(self, step: Callable, roots: tuple):
        self.step, self.roots = step, roots
        self.recordings: dict = {}
        self.traced = False  # a recording was refused: trace every call

    def _frozen(self, k):
        step = self.step

        def step_k(*args):
            return step(k, *args)

        # Found when the key is first seen, after earlier recordings: what they cached on
        # the roots is then an input too.
        reachable = jit_values(self.roots)
        return dr.freeze(step_k, state_fn=lambda *args: reachable)

    def __call__(self, k, *args):
        if self.traced:
            return self.step(k, *args)
        if k not in self.recordings:
            self.recordings[k] = self._frozen(k)
        try:
            with no_collection():
                return self.recordings[k](*args)
        except RuntimeError as e:
            # The step is pure and leaves its arguments as they were (it must: no ``+=``
            # on them), so tracing it gives what the recording would have. An error of
            # the step's own raises again.
            warnings.warn(f"rtref: Dr.Jit could not record the film's passes ({e}); "
                          "tracing each pass instead (the same image, more slowly)",
                          RuntimeWarning, stacklevel=2)
            self.traced = True
            return self.step(k, *args)


@contextmanager
def no_collection():
    """The block without Python's cyclic garbage collector (module docstring). What it
    would have collected waits until the block ends."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def jit_values(root) -> list:
    """The Dr.Jit arrays reachable from ``root`` through dataclass fields, attributes,
    containers, bound methods and closures (each object once), leaving out empty ones."""
    seen, out, todo = set(), [], [root]
    while todo:
        x = todo.pop()
        if id(x) in seen or x is None or isinstance(x, (str, bytes, int, float, bool,
                                                         type, np.ndarray)):
            continue
        seen.add(id(x))
        if dr.is_tensor_v(x):
            todo.append(x.array)
        elif dr.is_array_v(x) and dr.depth_v(x) > 1:
            todo.extend(x)
        elif dr.is_array_v(x):
            if x.index:  # variable 0: an empty array
                out.append(x)
        elif getattr(x, "IsTexture", False):
            out.append(x)  # Dr.Jit traverses its own textures
        elif isinstance(x, (list, tuple, set, frozenset)):
            todo.extend(x)
        elif isinstance(x, dict):
            todo.extend(x.values())
        elif inspect.ismethod(x):
            todo.extend((x.__self__, x.__func__))
        elif inspect.isfunction(x):
            todo.extend(c.cell_contents for c in (x.__closure__ or ()))
        elif inspect.ismodule(x) or (callable(x) and not hasattr(x, "__dict__")):
            continue
        else:
            if hasattr(x, "__dict__"):
                todo.extend(vars(x).values())
            # Slots, and the fields of a Dr.Jit struct (PCG32's state), hold no __dict__.
            for name in (*getattr(type(x), "__slots__", ()), *getattr(x, "DRJIT_STRUCT", ())):
                todo.append(getattr(x, name, None))
    return out
