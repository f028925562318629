"""A verdict's stated power: per quantity it tests, the error it finds with probability
at least 80 %, put into the verdict and shown in the report's tables."""

from __future__ import annotations

from rtref.validation.context import Verdict, esc, fmt

__all__ = ["POWER_LIMIT", "power_cell", "state_power"]

POWER_LIMIT = 0.01  # a verdict that cannot find a 1 % image-wide error says so


def state_power(v: Verdict, power: dict) -> None:
    """Put a verdict's power into ``v``: per quantity it tests, the error it finds with
    probability at least 80 % (``"image"``: an image-wide relative error, as
    :func:`rtref.validation.stats.compare` states it; a deterministic check finds every
    error past its tolerance). The note says so where the image-wide error is larger
    than :data:`POWER_LIMIT`."""
    v.measured["power_80"] = dict(power)
    image = power.get("image")
    if image is not None and image > POWER_LIMIT:
        v.note = (v.note + "; " if v.note else "") + (
            f"sure to find (80 %) only an image-wide error of {image:.1%}, "
            "not 1 %: the reference's or the render's noise is too large")


def power_cell(m: dict) -> str:
    """A verdict's stated power for a table cell: the image-wide error, or else each
    quantity's."""
    pw = m.get("power_80") or {}
    if "image" in pw or not pw:
        return fmt(pw.get("image"))
    return esc(", ".join(f"{k} {fmt(x)}" for k, x in pw.items()))
