"""The ``rtref`` command line (``shared/spec/interfaces.md``).

Exit status: 0 on success, 2 on bad input (usage, scene or file errors, conflicting
options), 1 on an internal failure. Messages go to stderr; nothing is written unless the
render finished, and the files one command writes appear together or not at all
(rtref.io.atomic.atomic_paths).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import traceback
import warnings
from pathlib import Path

from rtref import __version__
from rtref.io.atomic import atomic_paths, check_targets
from rtref.rendering.options import BY_NAME, OPTIONS, Option, resolve_options
from rtref.scene import SceneError

OUTPUT_SUFFIXES = (".exr", ".png", ".jpg", ".jpeg")


class UsageError(Exception):
    """A command-line option that cannot be used (exit status 2)."""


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


def _compare(args) -> int:
    from rtref.validation.compare import CompareInputError, run

    try:
        return run(args)
    except CompareInputError as e:
        raise UsageError(str(e)) from None


def _check_cluster(spec: str) -> None:
    from rtref.study.cluster import ClusterError, check_spec

    try:
        check_spec(spec)
    except ClusterError as e:
        raise UsageError(str(e)) from None


def _validate(args) -> int:
    _check_cluster(args.cluster)
    if args.scenes:
        from rtref.study.cluster import ClusterError
        from rtref.study.run import main as study

        try:
            return study(args)
        except ClusterError as e:  # Ray missing or unreachable: the finished jobs stay
            raise UsageError(str(e)) from None
    given = [f for f in ("integrators", "spp", "budgets", "reference", "reference_var",
                         "paths", "baseline", "width", "height", "max_depth")
             if getattr(args, f) is not None] + (["seeds"] if args.seeds != 1 else [])
    if given:
        raise UsageError(f"--{given[0].replace('_', '-')} compares integrators on scene "
                         "files: give SCENE... (the built-in suite takes --quick or "
                         "--full only)")
    try:
        from rtref.validation import run as report
    except ImportError as e:
        raise RuntimeError(f"the validation suite is not available ({e})") from None
    from rtref.study.cluster import ClusterError

    try:
        status = report.main(args)
    except ClusterError as e:  # Ray missing or unreachable: the finished jobs stay
        raise UsageError(str(e)) from None
    return 0 if status is None else int(status)


def _convert(args) -> int:
    from rtref.convert import convert_file

    _check_output(args.output, "output", (".xml",))
    check_targets(args.output)  # before converting; its meshes and images are checked with it
    options = {o.name: getattr(args, o.name) for o in OPTIONS
               if o.convert and getattr(args, o.name) is not None}
    convert_file(args.scene, args.output, plugins=args.plugins,
                 allow_outside_paths=args.allow_outside_paths, **options)
    return 0


def _check_output(path: Path, what: str, suffixes=OUTPUT_SUFFIXES) -> None:
    if path.suffix.lower() not in suffixes:
        raise UsageError(f"{what} {str(path)!r}: expected a file name ending in "
                         f"{', '.join(suffixes)}")
    if not path.parent.is_dir():
        raise UsageError(f"{what} {str(path)!r}: folder {str(path.parent)!r} does not exist")


def _warn_ignored(args, output: Path) -> None:
    """Say which given options have no effect on this render (stderr), naming both flags.

    An option that only some integrators or antialiasing modes read (its ``read_by``),
    given with an explicit choice that ignores it, is a warning, not an error: scripts that
    sweep integrators pass one set of options to all, as with Mitsuba's and pbrt's. With
    no choice (or "auto") the scene or the automatic choice may still use it.
    """
    for o in OPTIONS:
        if o.read_by is None or not o.cli or getattr(args, o.name) is None:
            continue
        chooser, readers = BY_NAME[o.read_by[0]], o.read_by[1]
        choice = getattr(args, chooser.name)
        if choice is None or choice == "auto" or choice in readers:
            continue
        print(f"rtref: warning: {o.flag} has no effect with {chooser.flag} {choice}: only "
              f"{chooser.flag} {' or '.join(readers)} uses it", file=sys.stderr)
    if args.exposure is not None and output.suffix.lower() == ".exr" and not args.show:
        print(f"rtref: warning: --exposure has no effect on the EXR output {str(output)!r}: "
              "an EXR holds linear radiance; exposure applies to PNG/JPEG and --show",
              file=sys.stderr)


def _render(args) -> int:
    import rtref

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = rtref.load(args.scene, allow_outside_paths=args.allow_outside_paths)
    for w in caught:
        print(f"rtref: warning: {w.message}", file=sys.stderr)
    output = args.output or args.scene.with_suffix(".exr")
    _check_output(output, "output")
    _warn_ignored(args, output)
    targets = [output]
    if args.variance is not None:
        _check_output(args.variance, "--variance", (".exr",))
        targets.append(args.variance)
    check_targets(*targets)  # before the render, which may take hours
    options = {o.name: getattr(args, o.name) for o in OPTIONS if o.cli}
    if args.chunks is not None or args.cluster is not None:
        return _render_chunks(args, scene, options, output, targets)

    from rtref.core.progress import Progress
    from rtref.rendering.render import render_result

    opts = resolve_options(scene, **options)
    show_bar = not args.quiet and (args.progress or sys.stderr.isatty())
    with warnings.catch_warnings(record=True) as caught, \
            Progress(total=opts.spp, enabled=show_bar) as bar:
        warnings.simplefilter("always")
        result = render_result(scene, progress=bar.update, options=opts)
    for w in caught:
        print(f"rtref: warning: {w.message}", file=sys.stderr)
    film, t = result.film, result.film.timing
    if opts.integrator == "auto":
        print(f"rtref: auto chose {result.integrator}: {result.reason}", file=sys.stderr)
    if opts.paths is not None:
        print(f"rtref: light paths {opts.paths}", file=sys.stderr)
    print(f"rtref: integrator {result.integrator}"
          f"{' (auto)' if opts.integrator == 'auto' else ''}; effects: "
          f"{result.effects.describe()}", file=sys.stderr)
    exposure = 0.0 if args.exposure is None else args.exposure
    with atomic_paths(*targets) as temps:  # the image and its variance, or neither
        rtref.write(temps[0], film.image, exposure=exposure)
        if args.variance is not None:
            from rtref.io import VARIANCE_DOF, write_exr

            write_exr(temps[1], film.variance, {VARIANCE_DOF: film.variance_dof})
    print(f"rtref: {opts.width}x{opts.height}, {film.spp} spp ({opts.aa}): wall time "
          f"{t.wall:.3f} s (kernel compilation {t.compile:.3f} s, execution "
          f"{t.execute:.3f} s), {t.samples_per_second / 1e6:.2f} M samples/s",
          file=sys.stderr)
    print(f"rtref: wrote {output.resolve()}", file=sys.stderr)
    if args.show:
        from rtref.io.show import show

        show(film.image, exposure=exposure, title=str(output))
    return 0


def _render_chunks(args, scene, options: dict, output: Path, targets: list[Path]) -> int:
    """``--chunks K`` / ``--cluster``: the render as K jobs, merged
    (:mod:`rtref.rendering.chunks`)."""
    import rtref
    from rtref.core.progress import Progress
    from rtref.rendering.chunks import chunk_sizes, render_chunks
    from rtref.study.cluster import ClusterError, executor

    where = args.cluster or "local"
    _check_cluster(where)
    k = args.chunks or 1
    opts = resolve_options(scene, **options)
    try:
        chunk_sizes(opts.spp, k)
    except ValueError as e:
        raise UsageError(str(e)) from None
    show_bar = not args.quiet and (args.progress or sys.stderr.isatty())
    given = {**options, "allow_outside_paths": args.allow_outside_paths or None}
    try:
        with executor(where) as ex, Progress(total=opts.spp, enabled=show_bar) as bar:
            r = render_chunks(str(args.scene), k, given, ex, progress=bar.update)
    except ClusterError as e:
        raise UsageError(str(e)) from None
    first = r.chunks[0]
    for w in dict.fromkeys(w for c in r.chunks for w in c.warnings):
        print(f"rtref: warning: {w}", file=sys.stderr)
    if opts.integrator == "auto":
        print(f"rtref: auto chose {first.integrator}: {first.reason}", file=sys.stderr)
    print(f"rtref: integrator {first.integrator}"
          f"{' (auto)' if opts.integrator == 'auto' else ''}; effects: {first.effects}",
          file=sys.stderr)
    exposure = 0.0 if args.exposure is None else args.exposure
    with atomic_paths(*targets) as temps:
        rtref.write(temps[0], r.mean, exposure=exposure)
        if args.variance is not None:
            from rtref.io import VARIANCE_DOF, write_exr

            write_exr(temps[1], r.variance, {VARIANCE_DOF: r.dof})
    print(f"rtref: {opts.width}x{opts.height}, {r.spp} spp ({opts.aa}) in {k} chunks on "
          f"{where}: wall time {r.wall:.3f} s (chunks: kernel compilation "
          f"{r.compile_seconds:.3f} s, execution {r.seconds:.3f} s)", file=sys.stderr)
    print(f"rtref: wrote {output.resolve()}", file=sys.stderr)
    if args.show:
        from rtref.io.show import show

        show(r.mean, exposure=exposure, title=str(output))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)  # exits with 2 on a usage error
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    if args.command == "render" and args.precision is not None:
        from rtref.core import precision

        if not precision.select(args.precision):  # this process already chose the other
            argv = sys.argv[1:] if argv is None else argv
            return subprocess.run([sys.executable, "-m", "rtref.cli", *argv],
                                  env=precision.child_env(args.precision)).returncode
    try:
        commands = {"render": _render, "convert": _convert, "compare": _compare,
                    "validate": _validate}
        return commands[args.command](args)
    except (SceneError, UsageError) as e:
        print(f"rtref: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"rtref: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rtref: interrupted; nothing written", file=sys.stderr)
        return 130
    except Exception as e:  # an internal failure: say so, keep the details
        if os.environ.get("RTREF_DEBUG"):
            traceback.print_exc()
        print(f"rtref: internal error: {type(e).__name__}: {e} (set RTREF_DEBUG=1 for the "
              "traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
