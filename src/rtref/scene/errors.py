"""The one error type for bad input, and how its messages quote what was found."""

from __future__ import annotations

from rtref.scene.location import Location


class SceneError(ValueError):
    """Bad input: a scene, option or file that rtref cannot use.

    The message says where (``file:line:column``), which element and attribute, what was
    found and what was expected; the command line prints exactly this message.
    """

    def __init__(self, message: str, location: Location | None = None):
        self.location = location
        super().__init__(f"{location}: {message}" if location is not None else message)


def show(value: str, limit: int = 200) -> str:
    """A value as quoted in a message, cut short so a huge attribute stays readable."""
    return value if len(value) <= limit else value[:limit] + "..."
