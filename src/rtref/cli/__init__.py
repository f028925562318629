"""The ``rtref`` command line (``shared/spec/interfaces.md``): what each command does, and
``main``; the arguments are parsed by :mod:`rtref.cli.parser`.

Exit status: 0 on success, 2 on bad input (usage, scene or file errors, conflicting
options), 1 on an internal failure. Messages go to stderr; nothing is written unless the
render finished, and the files one command writes appear together or not at all
(rtref.io.atomic.atomic_paths).
"""

from __future__ import annotations

import os
import subprocess
import sys
import traceback
import warnings
from pathlib import Path

from rtref.cli.parser import build_parser
from rtref.io.atomic import atomic_paths, check_targets
from rtref.rendering.options import BY_NAME, OPTIONS, resolve_options
from rtref.scene import SceneError

OUTPUT_SUFFIXES = (".exr", ".png", ".jpg", ".jpeg")


class UsageError(Exception):
    """A command-line option that cannot be used (exit status 2)."""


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
