"""``--show``: the image on screen (the report's "show on screen"), with matplotlib."""

from __future__ import annotations

import numpy as np


def show(image, exposure: float = 0.0, title: str = "rtref") -> None:
    """Display linear ``image`` (H, W, 3) sRGB-encoded after ``exposure`` stops.

    Without a display (no ``DISPLAY`` and a non-interactive backend) matplotlib cannot
    open a window; then this says so instead of failing silently.
    """
    import matplotlib

    from rtref.io.images import srgb_encode

    rgb = srgb_encode(np.clip(np.asarray(image) * 2.0**exposure, 0.0, 1.0))
    import matplotlib.pyplot as plt

    if matplotlib.get_backend().lower() in ("agg", "pdf", "svg", "ps", "cairo"):
        import sys

        print("rtref: --show: no display available (matplotlib backend "
              f"{matplotlib.get_backend()!r}); the image was written to disk", file=sys.stderr)
        return
    fig, ax = plt.subplots()
    ax.imshow(rgb, interpolation="nearest")
    ax.set_axis_off()
    ax.set_title(title)
    plt.show()
