"""The ``rtref`` command line's arguments: one parser per subcommand (``render``,
``convert``, ``compare``, ``validate``), the render options' flags declared once in
:mod:`rtref.rendering.options`, and the argparse types that check numbers. What each
command then does is :mod:`rtref.cli`. Building the parser loads no Dr.Jit: a render
picks its precision after reading the flags (rtref.core.precision).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rtref import __version__
from rtref.rendering.options import OPTIONS, Option

__all__ = ["build_parser"]


def _int_at_least(low: int):
    """An argparse type: an integer >= ``low``."""

    def convert(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, found {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, found {v}")
        return v

    return convert


_positive_int, _nonneg_int = _int_at_least(1), _int_at_least(0)


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, found {text!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number, found {text!r}")
    return v


def _add_options(parser: argparse.ArgumentParser, options: list[Option]) -> None:
    """Flags for render options (:mod:`rtref.rendering.options`). Their argparse default
    is None, "not given", so that the scene's ``<render>`` still applies; floats are only
    checked to be finite here, their bounds where every caller's values are
    (``resolve_options``)."""
    for o in options:
        kwargs: dict = {"metavar": o.metavar, "help": o.help_text}
        if o.kind == "choice":
            kwargs["choices"] = o.choices
        elif o.kind == "int":
            kwargs["type"] = _int_at_least(o.ge)
        elif o.kind == "float":
            kwargs["type"] = _finite
        parser.add_argument(o.flag, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rtref", description="A reference renderer in Dr.Jit.")
    p.add_argument("--version", action="version", version=f"rtref {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    r = sub.add_parser("render", help="render a scene file",
                       epilog="A render option the scene's <render> element gives overrides "
                              "the default stated here; a flag overrides both.")
    r.add_argument("scene", type=Path, help="scene file (XML)")
    r.add_argument("-o", "--output", type=Path,
                   help="output image: .exr (linear float32) or .png (sRGB); default: the "
                        "scene's name with .exr, next to the scene")
    _add_options(r, [o for o in OPTIONS if o.cli])
    r.add_argument("--precision", choices=("single", "double"),
                   help="32- or 64-bit floats for the whole render (default single)")
    r.add_argument("--exposure", type=_finite,
                   help="PNG/JPEG (and --show) exposure, stops (default 0)")
    r.add_argument("--variance", type=Path, help="also write the per-pixel variance (EXR)")
    r.add_argument("--allow-outside-paths", action="store_true",
                   help="let the scene read image files outside its folder")
    r.add_argument("--show", action="store_true", help="display the image when done")
    r.add_argument("--chunks", type=_positive_int, metavar="K",
                   help="split the render into K jobs with independent seeds and merge "
                        "their means and variances (default: one render)")
    r.add_argument("--cluster", metavar="WHERE",
                   help="where the chunks run: local (default), ray (RAY_ADDRESS or a "
                        "local Ray instance) or ray://HOST:PORT")
    bar = r.add_mutually_exclusive_group()
    bar.add_argument("--quiet", action="store_true", help="no progress bar")
    bar.add_argument("--progress", action="store_true",
                     help="show the progress bar even when stderr is not a terminal")
    c = sub.add_parser("convert", help="write an equivalent Mitsuba 3 scene")
    c.add_argument("scene", type=Path, help="scene file (XML)")
    c.add_argument("-o", "--output", type=Path, required=True,
                   help="Mitsuba scene file (.xml); meshes and images are written beside it")
    _add_options(c, [o for o in OPTIONS if o.convert])
    c.add_argument("--plugins", action="store_true",
                   help="use rtref's Python BSDF plugins for exact Phong and mixtures")
    c.add_argument("--allow-outside-paths", action="store_true",
                   help="let the scene read image files outside its folder")
    _add_compare(sub)
    _add_validate(sub)
    return p


def _add_validate(sub) -> None:
    v = sub.add_parser(
        "validate", help="run the validation suite, or compare integrators on scene files",
        description="Without SCENE: the built-in suite. With SCENE...: every integrator at "
        "every budget against a reference, jobs kept under DIR/jobs/ (a second run "
        "resumes). Exit status: 0 every verdict holds, 3 otherwise (or a verdict changed "
        "against --baseline), 2 bad input, 130 interrupted.")
    v.add_argument("scenes", nargs="*", type=Path, metavar="SCENE",
                   help="scene files to compare integrators on (rtref's format)")
    # argparse rejects both at once (exit 2: "argument --full: not allowed with argument
    # --quick") rather than one silently winning.
    suite = v.add_mutually_exclusive_group()
    suite.add_argument("--quick", action="store_true", help="the quick suite (minutes)")
    suite.add_argument("--full", action="store_true", help="the full suite (hours)")
    v.add_argument("-o", "--output", type=Path, default=Path("validation-report"),
                   help="report folder (default: validation-report); DIR/index.html")
    v.add_argument("--integrators", metavar="LIST",
                   help="comma-separated: rtref integrators and mitsuba:NAME (default: "
                   "every rtref integrator and mitsuba:path)")
    v.add_argument("--spp", metavar="LIST",
                   help="budgets as samples per pixel (sppm: passes), e.g. 4,16,64 "
                   "(default 16)")
    v.add_argument("--budgets", metavar="LIST", help="budgets as wall times, e.g. 2s,8s")
    v.add_argument("--seeds", type=int, default=1, metavar="N",
                   help="independent renders per integrator and budget (default 1)")
    v.add_argument("--reference", metavar="SPEC",
                   help="mitsuba:NAME@SPP, rtref:NAME@SPP or an EXR (default: chosen per "
                   "scene, and the report says why)")
    v.add_argument("--reference-var", metavar="EXR",
                   help="variance of an EXR reference's pixel means")
    v.add_argument("--paths", action="append", metavar="EXPR",
                   help="also compare on this light path class alone (a light path "
                   "expression, repeatable; rtref's integrators)")
    v.add_argument("--baseline", type=Path, metavar="DIR",
                   help="a previous report (folder or summary.json): write what changed "
                   "beyond noise to DIR/changes.json")
    v.add_argument("--cluster", default="local", metavar="WHERE",
                   help="where the jobs run: local (default), ray (RAY_ADDRESS or a local "
                   "Ray instance) or ray://HOST:PORT")
    v.add_argument("--width", type=int, help="image width (default: the scene's)")
    v.add_argument("--height", type=int, help="image height (default: the scene's)")
    v.add_argument("--max-depth", type=int, help="longest path (default: the scene's)")
    v.add_argument("--allow-outside-paths", action="store_true",
                   help="let the scenes read files outside their folders")


def _add_compare(sub) -> None:
    c = sub.add_parser("compare", help="decide statistically whether two renders differ",
                       description="Exit status: 0 same, 3 different, 2 bad input.")
    c.add_argument("test", type=Path,
                   help="EXR of pixel means (with --test-var) or a folder of renders")
    c.add_argument("ref", type=Path,
                   help="EXR of pixel means (with --ref-var) or a folder of renders")
    c.add_argument("--test-var", type=Path, metavar="V",
                   help="variance of TEST's pixel means (EXR; rtref render --variance)")
    c.add_argument("--ref-var", type=Path, metavar="V", help="variance of REF's pixel means")
    c.add_argument("--test-n", type=_finite, metavar="N",
                   help="samples behind each TEST mean, e.g. its spp (default 16)")
    c.add_argument("--ref-n", type=_finite, metavar="N",
                   help="samples behind each REF mean (default 16)")
    c.add_argument("--alpha", type=_finite, default=0.01,
                   help="false-positive rate of the verdict (default 0.01)")
    c.add_argument("--block", type=_positive_int, default=8,
                   help="side of the smallest tiles of the tile tests (default 8)")
    c.add_argument("--cross", choices=("scaled", "n", "none"), default="scaled",
                   help="floor each variance by the other render's (default scaled)")
    c.add_argument("--local", type=_nonneg_int, default=2,
                   help="radius of the neighbourhood variance floor (default 2; 0 off)")
    c.add_argument("-o", "--output", "--error-map", type=Path, metavar="ERRORMAP",
                   help="z-score map (.exr or .png); default <TEST>-error.exr beside TEST")
    c.add_argument("--json", type=Path, metavar="PATH", help="also write a JSON summary")
    c.add_argument("--no-metrics", action="store_true",
                   help="skip relMSE, SMAPE, FLIP and CIEDE2000")
