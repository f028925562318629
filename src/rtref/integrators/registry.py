"""The integrators rtref has, by name: the one list that the command line's choices,
the scene format's ``integrator`` attribute, the differentiable set and ``auto`` come
from.

An entry is ``name: "module:Class"``, the class an :class:`rtref.integrators.base.
Integrator`; the module is imported when the class is first asked for, so that the
command line can list the names without starting Dr.Jit. The order is the order of the
choices and the order in which ``auto`` tries the integrators for a light path
expression.
"""

from __future__ import annotations

import importlib
from functools import cache

ENTRIES = {
    "whitted": "rtref.integrators.whitted:Whitted",
    "path": "rtref.integrators.path:Path",
    "photon": "rtref.integrators.photon_mapping:PhotonMapping",
    "sppm": "rtref.integrators.sppm:SPPM",
}
NAMES = tuple(ENTRIES)


@cache
def get(name: str):
    """The integrator class registered as ``name``."""
    module, _, cls = ENTRIES[name].partition(":")
    return getattr(importlib.import_module(module), cls)


def differentiable() -> tuple[str, ...]:
    """The names of the integrators that ``rtref.render`` can differentiate."""
    return tuple(n for n in NAMES if get(n).differentiable)
