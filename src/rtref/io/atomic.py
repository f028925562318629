"""Atomic file writes: a temporary file in the target's folder, then one rename.

An interrupted render (Ctrl-C, a crash, a full disk) must never leave a truncated image
behind (the ``-o/--output`` contract in ``spec/interfaces.md``). Writers therefore never
open the target itself: they write a temporary sibling such as ``.out.tmp-1a2b3c4d.exr``
(same folder, so the rename cannot cross file systems; same suffix, so libraries that look
at the extension still work), which is flushed to disk and then moved onto the target
with :func:`os.replace`. Readers see either the old file or the complete new one.

A command that writes several files (an image and its variance, an error map and its
JSON summary) writes them together or not at all (:func:`atomic_paths`): every target is
checked before any is written, all are written to temporaries, and only then renamed;
a failure anywhere before the renames removes every temporary and touches no target.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Callable, Iterator
from pathlib import Path

__all__ = ["ImageWriteError", "atomic_path", "atomic_paths", "atomic_write",
           "check_targets"]


class ImageWriteError(OSError):
    """An output file could not be written; the message names the file and the reason.

    Parameters
    ----------
    path : str or os.PathLike
        The file that was to be written.
    reason : str
        What went wrong, phrased for the user (e.g. ``"folder 'out' does not exist"``).
    """

    def __init__(self, path: str | os.PathLike[str], reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"cannot write '{self.path}': {reason}")


def _check_target(target: Path) -> None:
    """Reject a target whose folder is missing or which is itself a folder.

    A missing output folder is an error rather than something to create: a typo in
    ``-o`` should not silently make a new directory tree.
    """
    folder = target.parent
    if not folder.exists():
        raise ImageWriteError(target, f"folder '{folder}' does not exist")
    if not folder.is_dir():
        raise ImageWriteError(target, f"'{folder}' is not a folder")
    if target.is_dir():
        raise ImageWriteError(target, "it is a folder")


def _create_temp(target: Path) -> Path:
    """Create an empty, uniquely named temporary sibling of ``target`` and return its path.

    ``os.open`` with mode ``0o666`` lets the umask decide the permissions, so the final
    file gets the same permissions a plain ``open(target, "w")`` would have given it
    (``tempfile.mkstemp`` would make it ``0o600``).
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        temp = target.with_name(f".{target.stem}.tmp-{secrets.token_hex(4)}{target.suffix}")
        try:
            fd = os.open(temp, flags, 0o666)
        except FileExistsError:
            continue
        except OSError as error:
            raise ImageWriteError(target, error.strerror or str(error)) from error
        os.close(fd)
        return temp
    raise ImageWriteError(target, "could not create a temporary file next to it")


def _fsync_file(path: Path) -> None:
    """Flush a file's data to disk so the rename never exposes an empty file."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_BINARY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(folder: Path) -> None:
    """Flush a folder's entry table so the rename itself survives a crash (POSIX only)."""
    if os.name != "posix":
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse fsync on folders; the data is already safe
    finally:
        os.close(fd)


def check_targets(*paths: str | os.PathLike[str]) -> list[Path]:
    """Check that each of ``paths`` can be written, before anything is.

    Raises
    ------
    ImageWriteError
        If a folder is missing, a target is a folder, or two targets name the same file
        (the second write would replace the first).
    """
    targets = [Path(p) for p in paths]
    seen: dict[Path, Path] = {}
    for target in targets:
        _check_target(target)
        key = target.resolve()
        if key in seen:
            raise ImageWriteError(target, f"it is also the target '{seen[key]}'; give "
                                          "each output its own file")
        seen[key] = target
    return targets


@contextlib.contextmanager
def atomic_paths(*paths: str | os.PathLike[str]) -> Iterator[list[Path]]:
    """Context manager yielding one temporary path per target, renamed onto the targets
    together when the block succeeds.

    Every target is checked (:func:`check_targets`) and every temporary created before
    the block runs. When the block ends normally each file is flushed to disk and then
    all are renamed; when it raises (any exception, ``KeyboardInterrupt`` included) every
    temporary is removed, the exception propagates and no target is touched.

    Parameters
    ----------
    *paths : str or os.PathLike
        The final files, all distinct. Their folders must exist.

    Yields
    ------
    list of pathlib.Path
        New, empty files next to each target with its suffix, e.g.
        ``.render.tmp-1a2b3c4d.exr`` for ``render.exr``, in the order of ``paths``.

    Raises
    ------
    ImageWriteError
        If a folder is missing, a target is a folder, two targets are the same file, or
        a temporary file cannot be created or renamed.
    """
    targets = check_targets(*paths)
    temps: list[Path] = []
    try:
        for target in targets:
            temps.append(_create_temp(target))
        yield temps
        for target, temp in zip(targets, temps, strict=True):
            try:
                _fsync_file(temp)
                # An existing file keeps its permissions, as with open(path, "w").
                with contextlib.suppress(FileNotFoundError):
                    os.chmod(temp, os.stat(target).st_mode & 0o7777)
            except OSError as error:
                raise ImageWriteError(target, error.strerror or str(error)) from error
        # Renames last, after every file is complete and on disk: a rename within a
        # folder allocates nothing, so only a change of the folder's permissions between
        # two renames could leave the earlier targets replaced and the later ones not.
        for target, temp in zip(targets, temps, strict=True):
            try:
                os.replace(temp, target)
            except OSError as error:
                raise ImageWriteError(target, error.strerror or str(error)) from error
    except BaseException:
        for temp in temps:
            with contextlib.suppress(OSError):
                os.unlink(temp)
        raise
    for folder in {t.parent for t in targets}:
        _fsync_folder(folder)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Context manager yielding a temporary path that replaces ``path`` on success.

    Write the complete file to the yielded path inside the ``with`` block. When the block
    ends normally the file is flushed to disk and renamed onto ``path``; when it raises
    (any exception, ``KeyboardInterrupt`` included) the temporary file is removed, the
    exception propagates and ``path`` is left exactly as it was (:func:`atomic_paths`
    with one target).

    Parameters
    ----------
    path : str or os.PathLike
        The final file. Its folder must exist.

    Yields
    ------
    pathlib.Path
        A new, empty file next to ``path`` with the same suffix, e.g.
        ``.render.tmp-1a2b3c4d.exr`` for ``render.exr``.

    Raises
    ------
    ImageWriteError
        If the folder is missing, ``path`` is a folder, or the temporary file cannot be
        created or renamed.
    """
    with atomic_paths(path) as (temp,):
        yield temp


def atomic_write(path: str | os.PathLike[str], write_fn: Callable[[Path], object]) -> Path:
    """Write a file atomically: ``write_fn`` writes a temporary file, which then replaces
    ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        The final file. Its folder must exist (a missing folder is an error, not created).
    write_fn : callable
        Called once as ``write_fn(temp_path)``; must write the complete file to
        ``temp_path`` (a :class:`pathlib.Path` with the same suffix as ``path``; the
        file already exists, empty, and may be overwritten). Its return value is ignored.

    Returns
    -------
    pathlib.Path
        ``path``, now holding the new file.

    Raises
    ------
    ImageWriteError
        As :func:`atomic_path`. An exception raised by ``write_fn`` propagates unchanged,
        after the temporary file has been removed; ``path`` is then untouched.
    """
    with atomic_path(path) as temp:
        write_fn(temp)
    return Path(path)
