"""Where an element of a scene was written, which every part of the description carries
so that later stages (the device scene, the converter, the validation suite) can still
report errors with the file, line and column (:class:`rtref.scene.errors.SceneError`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Location"]


@dataclass(frozen=True)
class Location:
    """Where an element was written: file, 1-based line and 1-based column."""

    file: str = "<python>"
    line: int = 0
    column: int = 0

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"
