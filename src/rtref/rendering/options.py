"""Render options: the one table that declares them, and their resolution.

Each option is declared once, as a field of :class:`Options`: its type, bounds, default,
help text, the integrators or antialiasing modes that read it, whether a scene's
``<render>`` element may set it and whether it is a flag of ``rtref render`` (and of
``rtref convert``). Everything else is generated from that table: the command line's
flags and its "has no effect" warnings (:mod:`rtref.cli`), the attributes of
``<render>`` (:mod:`rtref.scene.schema`), the option list in :func:`rtref.render`'s
docstring (:func:`format_option_docs`) and :func:`resolve_options`.

Options come from three places, highest first: the caller's arguments (the command
line's flags), the scene's ``<render>`` element, then the defaults declared here.

This module loads neither Dr.Jit nor the device layer: the scene reader and the command
line's parser read the table before a render has chosen its precision
(:mod:`rtref.core.precision`).
"""

from __future__ import annotations

import math
import os
import textwrap
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any

from rtref.device.aa_modes import AA_MODES
from rtref.integrators.registry import NAMES
from rtref.scene.errors import SceneError

if TYPE_CHECKING:  # pragma: no cover
    from rtref.scene.description import Scene

INTEGRATORS = ("auto", *NAMES)
KINDS = ("int", "float", "choice", "str", "bool")


@dataclass(frozen=True)
class Option:
    """The declaration of one render option.

    ``ge`` / ``gt``: the value must be >= ``ge`` or > ``gt``. ``read_by``: the option
    that chooses (``integrator`` or ``aa``) and the choices that read this option; other
    choices ignore it. A default of None means "computed" (``plots``) or "off"; the help
    states it in words (``default_text``).
    """

    kind: str
    help: str  # what the option does, without its default
    name: str = ""
    default: Any = None
    ge: float | None = None
    gt: float | None = None
    choices: tuple[str, ...] = ()
    read_by: tuple[str, tuple[str, ...]] | None = None
    scene: bool = False  # an attribute of the scene's <render> element
    cli: bool = True  # a flag of rtref render
    convert: bool = False  # a flag of rtref convert too
    metavar: str | None = None
    default_text: str | None = None

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    @property
    def expected(self) -> str:
        """What a valid value is, completing "found ..., expected ..."."""
        if self.kind == "int":
            text = f"an integer >= {self.ge}"
        elif self.kind == "float":
            text = "a finite number"
            if self.gt is not None:
                text += f" > {self.gt:g}"
            elif self.ge is not None:
                text += f" >= {self.ge:g}"
        elif self.kind == "choice":
            text = ("one of " if len(self.choices) > 1 else "") + ", ".join(
                f"'{c}'" for c in self.choices)
        elif self.kind == "bool":
            text = "True or False"
        else:
            text = "a string"
        return f"None or {text}" if self.default is None and self.kind == "choice" else text

    @property
    def help_text(self) -> str:
        """The help with the default, as ``--help`` and the docstring state it."""
        default = self.default_text if self.default is None else self.default
        return f"{self.help} (default {default})"

    def valid(self, value: Any) -> bool:
        if value is None and self.default is None:
            return True
        if self.kind == "int":
            return isinstance(value, int) and not isinstance(value, bool) and value >= self.ge
        if self.kind == "float":
            return (isinstance(value, (int, float)) and math.isfinite(value)
                    and (self.gt is None or value > self.gt)
                    and (self.ge is None or value >= self.ge))
        if self.kind == "choice":
            return isinstance(value, str) and value in self.choices
        if self.kind == "bool":
            return isinstance(value, bool)
        return isinstance(value, str)

    def check(self, value: Any) -> None:
        """Raise a :class:`SceneError` naming the option unless ``value`` is valid."""
        if not self.valid(value):
            raise SceneError(f"option {self.name}: found {value!r}, expected {self.expected}")


def _option(default: Any, kind: str, help: str, **declaration: Any) -> Any:
    return field(default=default, metadata={"option": Option(kind, help, **declaration)})


_PHOTON = ("integrator", ("photon",))
_PHOTON_SPPM = ("integrator", ("photon", "sppm"))
_ADAPTIVE = ("aa", ("adaptive",))


@dataclass
class Options:
    """Every render option, after defaults were applied (see the module docstring)."""

    integrator: str = _option(
        "auto", "choice", "integrator; auto chooses from what the scene contains and says "
        "which", choices=INTEGRATORS, scene=True, convert=True)
    spp: int = _option(16, "int", "samples (camera rays) per pixel",
                       ge=1, scene=True, convert=True)
    width: int = _option(256, "int", "image width in pixels", ge=1, scene=True,
                         convert=True)
    height: int = _option(192, "int", "image height in pixels", ge=1, scene=True,
                          convert=True)
    aa: str = _option(
        "stochastic", "choice", "antialiasing: pixel centres, a regular or a jittered grid "
        "of cells, or corner rays subdivided where they differ", choices=AA_MODES,
        scene=True, convert=True)
    plots: int | None = _option(
        None, "int", "antialiasing cells per pixel side", ge=1, scene=True,
        default_text="from spp and rays: the largest G with G^2 x rays <= spp")
    rays: int = _option(1, "int", "rays per antialiasing cell", ge=1, scene=True)
    aa_threshold: float = _option(
        0.05, "float", "adaptive: corner difference that triggers subdivision",
        read_by=_ADAPTIVE)
    aa_depth: int = _option(2, "int", "adaptive: subdivision levels", ge=0,
                            read_by=_ADAPTIVE)
    max_depth: int = _option(8, "int", "longest path in segments, as Mitsuba's max_depth",
                             ge=1, scene=True, convert=True)
    photons: int = _option(100_000, "int", "photon, sppm: photons emitted, per pass for sppm",
                           ge=1, read_by=_PHOTON_SPPM, scene=True)
    k: int = _option(50, "int", "photon: photons per radiance estimate", ge=1,
                     read_by=_PHOTON, scene=True)
    radius: float = _option(0.1, "float", "photon: maximum search distance of an estimate",
                            gt=0.0, read_by=_PHOTON_SPPM, scene=True)
    caustic_photons: int = _option(
        0, "int", "photon: shoot N photons apart for the caustic map; 0 shares one map",
        ge=0, read_by=_PHOTON, metavar="N")
    photon_filter: str = _option("box", "choice",
                                 "photon: weight of the photons in an estimate",
                                 choices=("box", "cone"), read_by=_PHOTON)
    final_gather: int = _option(
        0, "int", "photon: final gathering rays at the first diffuse vertex; 0 turns it off",
        ge=0, read_by=_PHOTON, metavar="RAYS")
    paths: str | None = _option(None, "str", "only light paths matching EXPR",
                                metavar="EXPR", default_text="every light path")
    subset: str | None = _option(None, "choice",
                                 "path: only the light paths Whitted's integrator follows",
                                 choices=("whitted",), read_by=("integrator", ("path",)),
                                 default_text="every light path")
    seed: int = _option(0, "int", "random seed", ge=0, scene=True, convert=True)
    # Trace only what the expression can accept; never changes an image (rtref.lpe.filter).
    prune: bool = _option(True, "bool", "internal: prune paths the expression cannot "
                          "accept", cli=False)


OPTIONS: tuple[Option, ...] = tuple(
    replace(f.metadata["option"], name=f.name, default=f.default) for f in fields(Options))
BY_NAME = {o.name: o for o in OPTIONS}


def format_option_docs() -> str:
    """The option list of :func:`rtref.render`'s docstring (its test keeps them equal)."""
    lines = ["Options (all optional; each overrides the scene's ``<render>``, which "
             "overrides the default):", ""]
    for o in OPTIONS:
        if o.cli:
            name = f"``{o.name}``" + (f", {o.expected}" if o.kind == "choice" else "")
            lines += textwrap.wrap(f"- {name}: {o.help_text}.", 88,
                                   subsequent_indent="  ", break_on_hyphens=False)
    return "\n".join(lines)


def resolve_options(scene: Scene, options: Options | None = None, **given: Any) -> Options:
    """Merge the caller's options over the scene's ``<render>`` over the defaults.

    ``given`` maps option names to values (None: not given). Already resolved
    ``options`` (for this scene) come back as they are, so that a caller that resolved
    them once can hand them on; nothing else may be given with them.
    """
    if options is not None:
        if not isinstance(options, Options) or any(v is not None for v in given.values()):
            raise TypeError("resolve_options: pass resolved Options alone, or option values")
        return options
    unknown = sorted(set(given) - set(BY_NAME))
    if unknown:
        raise SceneError(f"unknown render option(s) {', '.join(unknown)}; expected one "
                         f"of {', '.join(sorted(BY_NAME))}")
    opts = Options()
    for o in OPTIONS:
        v = given.get(o.name)
        if v is None:
            v = getattr(scene.render, o.name, None)
        if v is not None:
            setattr(opts, o.name, v)
    for o in OPTIONS:
        o.check(getattr(opts, o.name))
    if opts.plots is None:
        from rtref.device.camera import grid_size

        opts.plots = grid_size(opts.spp, opts.rays)
    if opts.paths is not None:
        from rtref.lpe import compile_lpe

        compile_lpe(opts.paths)  # raises LPEError (a SceneError) with the column
    from rtref.scene.limits import check_csg_size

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
    if opts.integrator in BY_NAME["photons"].read_by[1] and photons > have:
        raise SceneError(
            f"photons {opts.photons}: needs about {photons / 2**30:.1f} GiB, more than "
            f"this machine's {have / 2**30:.1f} GiB")
