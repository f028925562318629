"""What a conversion could not do exactly: the warnings, collected as they arise.

Nothing is dropped or approximated silently: every part of the converter that chooses an
approximation says so here, naming the element (file, line and column where known) and
the size of the difference. The result carries the list (``Conversion.warnings``),
``rtref convert`` prints it to stderr and writes it into the XML as a comment, and
``rtref.to_mitsuba`` issues each as a :class:`ConversionWarning`.
"""

from __future__ import annotations

__all__ = ["ConversionWarning", "Notes"]


class ConversionWarning(UserWarning):
    """A part of the scene that the Mitsuba scene reproduces only approximately."""


class Notes:
    """An ordered list of warnings without repeats."""

    def __init__(self) -> None:
        self.items: list[str] = []

    def warn(self, message: str) -> None:
        if message not in self.items:
            self.items.append(message)

    def __bool__(self) -> bool:
        return bool(self.items)
