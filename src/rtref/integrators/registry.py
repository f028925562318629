"""The integrators rtref has, by name: the one list the command line, the scene format
and the renderer take their choices from."""

from __future__ import annotations

NAMES = ("whitted", "path", "photon", "sppm")
