"""Values read from Mitsuba objects for the Mitsuba reader: arrays, colours, transforms,
their decomposition into rtref's placements, and the one error that lists every problem."""

from __future__ import annotations

import math

import numpy as np

from rtref.scene.description import Transform
from rtref.scene.errors import SceneError

__all__ = ["arr", "fail", "matrix", "rgb", "rotation_turns", "similarity", "transform_mesh",
           "vec"]


def arr(v) -> np.ndarray:
    return np.array(v, dtype=np.float64).ravel()


def vec(v) -> tuple[float, float, float]:
    a, b, c = (float(x) for x in np.asarray(v).ravel())
    return (a, b, c)


def rgb(v) -> np.ndarray | None:
    """A constant colour: three channels, or one (a uniform spectrum) broadcast."""
    if v is None:
        return None
    v = arr(v)
    return np.repeat(v, 3) if v.size == 1 else v


def matrix(t) -> np.ndarray:
    """The 4x4 (or 3x3 for a 2D transform) matrix of a Mitsuba transform, float64."""
    m = np.array(t.matrix, dtype=np.float64)
    n = int(round(math.sqrt(m.size)))
    return m.reshape(n, n)


def transform_mesh(M: np.ndarray, P: np.ndarray, N: np.ndarray | None
                   ) -> tuple[np.ndarray, np.ndarray | None]:
    """Positions ``M p`` and normals ``M^-T n`` (as Mitsuba transforms them) in float64."""
    P = P @ M[:3, :3].T + M[:3, 3]
    if N is not None:
        N = N @ np.linalg.inv(M[:3, :3])  # (M^-T n)^T = n^T M^-1
        N = N / np.linalg.norm(N, axis=1, keepdims=True)
    return P, N


def fail(name: str, problems: list[str]) -> None:
    if problems:
        lines = "\n  ".join(problems)
        raise SceneError(f"{name}: this Mitsuba scene uses what rtref cannot render "
                         f"({len(problems)}):\n  {lines}")


def rotation_turns(R: np.ndarray) -> tuple[float, float, float]:
    """``(x, y, z)`` in fractions of a turn with ``R = Rz(z) Ry(y) Rx(x)`` (scene
    format), for a proper rotation ``R``."""
    cb = math.hypot(R[0, 0], R[1, 0])
    b = math.atan2(-R[2, 0], cb)
    if cb > 1e-9:
        a, c = math.atan2(R[1, 0], R[0, 0]), math.atan2(R[2, 1], R[2, 2])
    else:  # gimbal lock: only a - c (or a + c) is defined; put it all in z
        a, c = math.atan2(-R[0, 1], R[1, 1]), 0.0
    turns = (c / (2.0 * math.pi), b / (2.0 * math.pi), a / (2.0 * math.pi))
    back = Transform(rotate=turns).rotation_matrix()
    if not np.allclose(back, R, atol=1e-6):
        raise AssertionError(f"rotation decomposition failed for {R}")
    return turns


def similarity(M: np.ndarray) -> tuple[np.ndarray, float] | None:
    """``(R, s)`` with ``M = s R``, R a proper rotation, s > 0; None where ``M`` (3x3)
    is no such uniform scaled rotation."""
    if not np.linalg.det(M) > 0.0:
        return None
    s = float(np.linalg.norm(M, axis=0).mean())
    R = M / s
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-5):
        return None
    return R, s
