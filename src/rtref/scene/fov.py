"""Mitsuba's field-of-view axes (its ``parse_fov``): the horizontal angle of an image of
some shape whose angle along another axis is given, and back. A Mitsuba file's camera
keeps its axis's angle when an image of another shape is asked for
(:meth:`rtref.scene.description.Camera.horizontal_fov`)."""

from __future__ import annotations

import math

__all__ = ["axis_angle", "horizontal_fov"]


def horizontal_fov(angle: float, axis: str, aspect: float) -> float:
    """Mitsuba's ``parse_fov``: the horizontal angle of an image of ``aspect`` (width /
    height) whose angle along ``axis`` is ``angle`` degrees."""
    if axis in ("smaller", "larger"):
        axis = "y" if (aspect > 1) == (axis == "smaller") else "x"
    t = math.tan(0.5 * math.radians(angle))
    if axis == "x":
        return angle
    if axis == "y":
        return math.degrees(2.0 * math.atan(t * aspect))
    if axis == "diagonal":
        return math.degrees(2.0 * math.atan(t / math.sqrt(1.0 + 1.0 / (aspect * aspect))))
    raise ValueError(f"fov axis {axis!r}, expected x, y, diagonal, smaller or larger")


def axis_angle(x_fov: float, axis: str, aspect: float) -> float:
    """The inverse of :func:`horizontal_fov`: the angle along ``axis`` of an image of
    ``aspect`` whose horizontal angle is ``x_fov`` degrees."""
    if axis in ("smaller", "larger"):
        axis = "y" if (aspect > 1) == (axis == "smaller") else "x"
    t = math.tan(0.5 * math.radians(x_fov))
    if axis == "x":
        return x_fov
    if axis == "y":
        return math.degrees(2.0 * math.atan(t / aspect))
    if axis == "diagonal":
        return math.degrees(2.0 * math.atan(t * math.sqrt(1.0 + 1.0 / (aspect * aspect))))
    raise ValueError(f"fov axis {axis!r}, expected x, y, diagonal, smaller or larger")
