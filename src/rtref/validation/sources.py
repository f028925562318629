"""Where the suite's scenes came from, so that their renders can be jobs
(:mod:`rtref.study.jobs`), which name a scene by its file or its XML text.

:mod:`rtref.validation.scenes` remembers each scene it loads. A scene changed after
loading (calibration scales its lights, for one) is no longer what its source says: a
fingerprint of the scene, taken when it was loaded and checked at each use, tells, and
such a scene is rendered directly, not as a job.
"""

from __future__ import annotations

import hashlib
import weakref

__all__ = ["remember", "source_of"]

# id(scene) -> (a weak reference to it, file path or None, XML text or None, fingerprint)
_SOURCES: dict[int, tuple] = {}


def _fingerprint(scene) -> str:
    import numpy as np

    # A scene's NumPy scalars print as their type's repr unless some import switches
    # NumPy to its legacy printing (colour-science sets 1.13's), which would make every
    # scene loaded before it look changed.
    with np.printoptions(legacy=False):
        return hashlib.sha256(repr(scene).encode()).hexdigest()


def remember(scene, path: str | None, text: str | None):
    """Note that ``scene`` is the scene of file ``path`` or of XML ``text``; returns it."""
    _SOURCES[id(scene)] = (weakref.ref(scene), path, text, _fingerprint(scene))
    return scene


def source_of(scene) -> tuple[str | None, str | None] | None:
    """``(path, text)`` of a remembered scene that is unchanged since (one of the two is
    None), else None."""
    entry = _SOURCES.get(id(scene))
    if entry is None or entry[0]() is not scene or entry[3] != _fingerprint(scene):
        return None
    return entry[1], entry[2]
