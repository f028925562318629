"""The progress bar (tqdm, to stderr), or nothing when disabled."""

from __future__ import annotations

import sys


class Progress:
    """Counts samples per pixel as passes finish; a no-op when ``enabled`` is false."""

    def __init__(self, total: int, enabled: bool, unit: str = "spp"):
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit=unit, file=sys.stderr, leave=False,
                             dynamic_ncols=True, desc="rendering")

    def update(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.close()
