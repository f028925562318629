"""Render options: their declarations, defaults, and resolution.

Options come from three places, highest first: the caller's arguments (the command
line's flags), the scene's ``<render>`` element, then rtref's defaults below.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields

from rtref.device.camera import AA_MODES, grid_size
from rtref.integrators.registry import NAMES
from rtref.scene.description import Scene
from rtref.scene.errors import SceneError
from rtref.scene.limits import check_csg_size

INTEGRATORS = ("auto", *NAMES)


@dataclass
class Options:
    """Every render option, after defaults were applied (see the module docstring)."""

    integrator: str = "auto"
    width: int = 256
    height: int = 192
    spp: int = 16
    aa: str = "stochastic"
    plots: int | None = None  # cells per pixel side; default from spp and rays
    rays: int = 1  # rays per cell
    max_depth: int = 8
    photons: int = 100_000
    k: int = 50
    radius: float = 0.1
    seed: int = 0
    aa_threshold: float = 0.05  # adaptive: largest corner difference left alone
    aa_depth: int = 2  # adaptive: subdivision levels
    subset: str | None = None  # path: "whitted" renders only Whitted's light paths
    final_gather: int = 0  # photon: gather rays at the first smooth vertex
    photon_filter: str = "box"  # photon: "box" or "cone" (Jensen's cone filter)
    caustic_photons: int = 0  # photon: a separate caustic pass of this many photons
    paths: str | None = None  # a light path expression (rtref.lpe), e.g. "LS+DE"
    prune: bool = True  # internal: trace only what the expression can accept


def _check_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise SceneError(f"option {name}: found {value!r}, expected an integer >= {low}")
    return value


def resolve_options(scene: Scene, **given) -> Options:
    """Merge the caller's options over the scene's ``<render>`` over the defaults."""
    names = {f.name for f in fields(Options)}
    unknown = sorted(set(given) - names)
    if unknown:
        raise SceneError(f"unknown render option(s) {', '.join(unknown)}; expected one "
                         f"of {', '.join(sorted(names))}")
    opts = Options()
    for f in fields(Options):
        v = given.get(f.name)
        if v is None:
            v = getattr(scene.render, f.name, None)
        if v is not None:
            setattr(opts, f.name, v)
    for name, low in (("width", 1), ("height", 1), ("spp", 1), ("rays", 1),
                      ("max_depth", 1), ("photons", 1), ("k", 1), ("seed", 0),
                      ("aa_depth", 0), ("final_gather", 0), ("caustic_photons", 0)):
        _check_int(name, getattr(opts, name), low)
    if not (isinstance(opts.radius, (int, float)) and 0 < opts.radius < float("inf")):
        raise SceneError(f"option radius: found {opts.radius!r}, expected a finite number > 0")
    if opts.plots is not None:
        _check_int("plots", opts.plots, 1)
    else:
        opts.plots = grid_size(opts.spp, opts.rays)
    if opts.integrator not in INTEGRATORS:
        raise SceneError(f"option integrator: found {opts.integrator!r}, expected one of "
                         f"{', '.join(INTEGRATORS)}")
    if opts.photon_filter not in ("box", "cone"):
        raise SceneError(f"option photon_filter: found {opts.photon_filter!r}, expected "
                         "'box' or 'cone'")
    if opts.subset not in (None, "whitted"):
        raise SceneError(f"option subset: found {opts.subset!r}, expected None or 'whitted'")
    if opts.paths is not None:
        from rtref.lpe import compile_lpe

        compile_lpe(opts.paths)  # raises LPEError (a SceneError) with the column
    if opts.aa not in AA_MODES:
        raise SceneError(f"option aa: found {opts.aa!r}, expected one of "
                         f"{', '.join(AA_MODES)}")
    check_memory(opts)
    check_csg_size(scene)
    return opts


# Bytes a stored photon takes: position, power and direction (float32 x 3 each), flags.
PHOTON_BYTES = 40


def check_memory(opts: Options) -> None:
    """Refuse a resolution or photon count whose buffers cannot fit in this machine's
    memory, before anything is allocated."""
    try:
        have = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return
    # Per pixel: two RGB float32 sums, the mean, variance and the two output tensors.
    pixels = opts.width * opts.height * 6 * 3 * 4
    if pixels > have:
        raise SceneError(
            f"resolution {opts.width} x {opts.height}: needs about {pixels / 2**30:.1f} "
            f"GiB of image buffers, more than this machine's {have / 2**30:.1f} GiB")
    photons = opts.photons * PHOTON_BYTES
    if opts.integrator in ("photon", "sppm") and photons > have:
        raise SceneError(
            f"photons {opts.photons}: needs about {photons / 2**30:.1f} GiB, more than "
            f"this machine's {have / 2**30:.1f} GiB")
