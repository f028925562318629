"""The antialiasing modes the camera has, by name: the one list the command line, the
scene format and the renderer take their choices from.

Kept apart from :mod:`rtref.device.camera`, which imports Dr.Jit, so that reading a scene
or building the command line's parser does not load the backend before a render chooses
its precision (:mod:`rtref.core.precision`).
"""

from __future__ import annotations

AA_MODES = ("none", "super", "stochastic", "adaptive")
