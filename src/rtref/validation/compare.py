"""``rtref compare TEST REF``: do two renders differ? (``shared/spec/interfaces.md``)

Each of TEST and REF is either

* an EXR of the pixel means with a variance EXR beside it (``--test-var``,
  ``--ref-var``: the variance of each pixel *mean*, as ``rtref render --variance``
  writes it), and optionally the number of samples behind each mean (``--test-n``,
  ``--ref-n``, e.g. the spp); or
* a folder of independent renders of the same scene (every ``*.exr`` in it except
  files whose name ends in ``-var``, ``_var``, ``.var``, ``-variance`` or
  ``_variance``, which are taken for variance images): their mean, the variance of
  that mean, and ``n`` = the number of renders.

The samples behind an EXR of means are not stored in the file; ``--test-n`` and
``--ref-n`` default to 16 (rtref's default ``--spp``). ``n`` sets the float32
resolution of the variance and, unless the variance EXR records them (``rtref render
--variance`` writes the header attribute ``rtrefVarianceDof``: its estimate of a
stratified pixel has fewer than ``spp - 1``, :mod:`rtref.rendering.film`), the degrees of freedom
of the per-pixel t tests, ``n - 1`` (the variance floors pool many pixels, so their
degrees of freedom hardly depend on it): the default is conservative for renders of 16
or more samples; give the true count for fewer.

The test (:func:`rtref.validation.stats.compare`): ``--alpha`` (default 0.01) is the
verdict's false-positive rate; ``--block`` (8) the smallest tile side; ``--cross``
(``scaled``, ``n`` or ``none``) and ``--local`` (radius, default 2; 0 off) the
variance floors of :mod:`rtref.validation.variance`.

Output: the verdict (``same`` / ``different``), the p-value and the test on stdout; an
error map, the signed z-score map (``Comparison.z``; ``.exr``: each channel's signed z,
clipped to +-1000; ``.png``: red where TEST is brighter, blue where darker, full
intensity at ``|z| = 5``), by default ``<TEST>-error.exr`` beside TEST (for a folder:
beside the folder); with ``--json`` a JSON summary. Exit status 0 for ``same``, 3 for
``different``, 2 for bad input (nothing written then).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rtref.io import (
    VARIANCE_DOF,
    atomic_paths,
    check_targets,
    exr_attribute,
    read_image,
    write_image,
)
from rtref.validation.metrics import z_map_image
from rtref.validation.stats import Comparison, Estimate, compare

__all__ = ["CompareInputError", "DEFAULT_N", "EXIT_DIFFERENT", "EXIT_SAME", "load_estimate",
           "run"]

DEFAULT_N = 16  # samples behind an EXR of means when not given (rtref's default spp)
EXIT_SAME, EXIT_DIFFERENT = 0, 3
_VARIANCE_SUFFIXES = ("-var", "_var", ".var", "-variance", "_variance")
_Z_CLIP = 1000.0


class CompareInputError(Exception):
    """Bad input to ``rtref compare`` (exit status 2); the message says what and where."""


@dataclass
class Inputs:
    """What one side of the comparison was made from, for the JSON summary."""

    kind: str  # "exr" or "folder"
    path: Path
    files: list[Path]
    n: float

    def to_dict(self) -> dict:
        return {"kind": self.kind, "path": str(self.path), "n": self.n,
                "files": [str(f) for f in self.files]}


def _read(path: Path, what: str) -> np.ndarray:
    if path.suffix.lower() != ".exr":
        raise CompareInputError(f"{what} {str(path)!r}: expected an EXR file (linear "
                                "values; PNG and JPEG are tone-mapped and cannot be tested)")
    if not path.is_file():
        raise CompareInputError(f"{what} {str(path)!r}: no such file")
    return read_image(path).astype(np.float64)


def _renders_in(folder: Path) -> list[Path]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".exr" and p.is_file()
                   and not p.stem.lower().endswith(_VARIANCE_SUFFIXES))
    return files


def load_estimate(path: Path, var: Path | None, n: float | None,
                  what: str) -> tuple[Estimate, Inputs]:
    """One side of the comparison from the command line's arguments.

    Parameters
    ----------
    path : pathlib.Path
        An EXR of pixel means, or a folder of independent renders.
    var : pathlib.Path or None
        The variance EXR for an EXR of means (required there; not allowed for a folder).
    n : float or None
        Samples behind each mean for an EXR (default :data:`DEFAULT_N`); not allowed for
        a folder, whose ``n`` is its number of renders.
    what : str
        ``"TEST"`` or ``"REF"``, for messages.

    Raises
    ------
    CompareInputError
        Missing or unreadable files, shape mismatches, a missing variance, non-finite
        or negative values.
    """
    flag = f"--{what.lower()}"
    if path.is_dir():
        if var is not None:
            raise CompareInputError(f"{flag}-var: {what} {str(path)!r} is a folder of "
                                    "renders; their variance comes from the renders")
        if n is not None:
            raise CompareInputError(f"{flag}-n: {what} {str(path)!r} is a folder; its n is "
                                    "the number of renders in it")
        files = _renders_in(path)
        if len(files) < 2:
            raise CompareInputError(f"{what} {str(path)!r}: a folder of renders needs at "
                                    f"least 2 EXR files, found {len(files)}")
        images = [_read(f, what) for f in files]
        for f, im in zip(files, images, strict=True):
            if im.shape != images[0].shape:
                raise CompareInputError(f"{what} {str(f)!r}: size {im.shape[1]}x"
                                        f"{im.shape[0]} differs from {str(files[0])!r}'s "
                                        f"{images[0].shape[1]}x{images[0].shape[0]}")
        try:
            est = Estimate.from_renders(images)
        except ValueError as e:
            raise CompareInputError(f"{what} {str(path)!r}: {e}") from None
        return est, Inputs("folder", path, files, len(files))
    if not path.exists():
        raise CompareInputError(f"{what} {str(path)!r}: no such file or folder")
    if var is None:
        raise CompareInputError(f"{what} {str(path)!r} is an EXR of pixel means: give its "
                                f"variance with {flag}-var VAR.exr (rtref render --variance "
                                "writes one), or pass a folder of independent renders")
    mean, variance = _read(path, what), _read(var, f"{flag}-var")
    if variance.shape != mean.shape:
        raise CompareInputError(f"{flag}-var {str(var)!r}: size {variance.shape[1]}x"
                                f"{variance.shape[0]} differs from {what}'s "
                                f"{mean.shape[1]}x{mean.shape[0]}")
    n = DEFAULT_N if n is None else n
    # rtref render --variance records its estimate's degrees of freedom (fewer than
    # n - 1 for stratified rays, rtref.rendering.film); other files' are n - 1.
    dof = exr_attribute(var, VARIANCE_DOF)
    try:
        est = Estimate(mean, variance, n, dof=dof)
    except ValueError as e:
        raise CompareInputError(f"{what} {str(path)!r} with {flag}-var {str(var)!r}: "
                                f"{e}") from None
    return est, Inputs("exr", path, [path, var], n)


def default_error_map(test: Path) -> Path:
    """``<TEST stem>-error.exr`` beside TEST (a folder: beside the folder)."""
    if test.is_dir():
        test = test.resolve()
        return test.parent / f"{test.name}-error.exr"
    return test.with_name(f"{test.stem}-error.exr")


def _check_output(path: Path, what: str, suffixes: tuple[str, ...]) -> None:
    if path.suffix.lower() not in suffixes:
        raise CompareInputError(f"{what} {str(path)!r}: expected a file name ending in "
                                f"{', '.join(suffixes)}")
    if not path.parent.is_dir():
        raise CompareInputError(f"{what} {str(path)!r}: folder {str(path.parent)!r} does "
                                "not exist")


def _check_not_an_input(targets: list[Path], args) -> None:
    """An output that names an input would overwrite it with the comparison's result."""
    inputs = [p for p in (args.test, args.ref, args.test_var, args.ref_var) if p is not None]
    for target in targets:
        for source in inputs:
            if target.resolve() == source.resolve():
                raise CompareInputError(f"output {str(target)!r} is also the input "
                                        f"{str(source)!r}; write the result elsewhere")


def write_error_map(path: Path, result: Comparison) -> None:
    """The z map: per-channel signed z in an EXR, the colour-coded map in a PNG."""
    if path.suffix.lower() == ".exr":
        z = np.clip(np.nan_to_num(result.channel_z, posinf=_Z_CLIP, neginf=-_Z_CLIP),
                    -_Z_CLIP, _Z_CLIP)
        write_image(path, z.astype(np.float32))
    else:
        write_image(path, z_map_image(result.z))


def _describe(result: Comparison, inputs: tuple[Inputs, Inputs]) -> list[str]:
    test_in, ref_in = inputs
    rel = "<=" if result.verdict == "different" else ">"
    lines = [f"verdict: {result.verdict}",
             f"p-value: {result.p_value:.4g} ({rel} alpha = {result.alpha:g})",
             f"test: {result.test}",
             "families: " + ", ".join(f"{k} p={v:.3g}" for k, v in result.family_p.items()),
             f"inputs: TEST {test_in.kind} n={test_in.n:g}, REF {ref_in.kind} "
             f"n={ref_in.n:g}"]
    if result.metrics:
        lines.append("metrics (descriptive): " + ", ".join(
            f"{k} {v:.4g}" for k, v in result.metrics.items()))
    return lines


def run(args) -> int:
    """``rtref compare`` with parsed arguments; returns the exit status (0 or 3).

    Raises
    ------
    CompareInputError
        For bad input (the command line prints it and exits with 2).
    """
    if not 0 < args.alpha < 1:
        raise CompareInputError(f"--alpha {args.alpha:g}: expected a number in (0, 1)")
    for flag, n in (("--test-n", args.test_n), ("--ref-n", args.ref_n)):
        if n is not None and not n >= 2:
            raise CompareInputError(f"{flag} {n:g}: expected at least 2 samples")
    error_map = args.output or default_error_map(args.test)
    _check_output(error_map, "error map", (".exr", ".png"))
    targets = [error_map]
    if args.json is not None:
        _check_output(args.json, "--json", (".json",))
        targets.append(args.json)
    _check_not_an_input(targets, args)
    check_targets(*targets)
    test, test_in = load_estimate(args.test, args.test_var, args.test_n, "TEST")
    ref, ref_in = load_estimate(args.ref, args.ref_var, args.ref_n, "REF")
    if test.mean.shape != ref.mean.shape:
        raise CompareInputError(f"TEST is {test.shape[1]}x{test.shape[0]} but REF is "
                                f"{ref.shape[1]}x{ref.shape[0]}: the renders must have "
                                "the same size")
    result = compare(test, ref, alpha=args.alpha, block=args.block, cross=args.cross,
                     local=args.local, metrics=not args.no_metrics)
    for line in _describe(result, (test_in, ref_in)):
        print(line)
    text = None
    if args.json is not None:
        summary = result.to_dict() | {"test_input": test_in.to_dict(),
                                      "ref_input": ref_in.to_dict(),
                                      "error_map": str(error_map)}
        text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
    with atomic_paths(*targets) as temps:  # the error map and the summary, or neither
        write_error_map(temps[0], result)
        if text is not None:
            temps[1].write_text(text)
    print(f"error map: {error_map}")
    if args.json is not None:
        print(f"summary: {args.json}")
    sys.stdout.flush()
    return EXIT_DIFFERENT if result.verdict == "different" else EXIT_SAME

