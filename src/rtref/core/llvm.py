"""Find a libLLVM that Dr.Jit's CPU backend can use, before ``drjit`` is imported.

Dr.Jit 1.5 needs libLLVM >= 16: with 14 or 15 it aborts the process while compiling
(``LLVM ERROR: Cannot select ... fminimum``). Left alone, Dr.Jit loads the
highest-numbered system library it sees, which on Debian 12 is 15. So rtref decides:

1. ``DRJIT_LIBLLVM_PATH`` if the user set it (it must name a version >= 16);
2. a libLLVM installed by pip into the running environment, e.g. by the
   ``karellen-llvm-core`` wheel (a dependency of rtref), which puts ``libLLVM.so.NN``
   into ``<prefix>/lib``;
3. the newest system library >= 16 (Debian's ``libllvm16`` ... ``libllvm19``).

The choice is written to ``DRJIT_LIBLLVM_PATH``, which Dr.Jit reads when it starts.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

MIN_VERSION = 16

_SYSTEM_DIRS = (
    "/usr/lib/x86_64-linux-gnu",
    "/usr/lib/aarch64-linux-gnu",
    "/usr/lib64",
    "/usr/lib",
    "/usr/local/lib",
    "/opt/homebrew/opt/llvm/lib",
    "/usr/local/opt/llvm/lib",
)

# libLLVM-19.so.1, libLLVM.so.23.1, libLLVM-17.dylib, libLLVM.so.19.1 ...
_NAME = re.compile(r"^libLLVM(?:-(\d+))?(?:\.\d+)*\.(?:so|dylib)(?:\.(\d+))?(?:\.\d+)*$")


class LLVMNotFoundError(RuntimeError):
    """No libLLVM >= 16 could be found for Dr.Jit's CPU backend."""


def llvm_version(path: str | os.PathLike) -> int | None:
    """Major version encoded in a libLLVM file name, or None if the name carries none."""
    m = _NAME.match(Path(path).name)
    if m is None:
        return None
    major = m.group(1) or m.group(2)
    return int(major) if major else None


def _candidates(folder: Path) -> list[tuple[int, Path]]:
    found = []
    if folder.is_dir():
        for p in folder.glob("libLLVM*"):
            v = llvm_version(p)
            if v is not None and p.is_file():
                found.append((v, p))
    return found


def _pip_dirs() -> list[Path]:
    prefixes = {Path(sys.prefix), Path(sys.base_prefix), Path(sys.executable).parent.parent}
    return [p / "lib" for p in prefixes]


def _system_dirs() -> list[Path]:
    dirs = [Path(d) for d in _SYSTEM_DIRS]
    dirs += sorted(Path("/usr/lib").glob("llvm-*/lib"))
    return dirs


def find_libllvm(environ: dict | None = None) -> Path:
    """Return the libLLVM that Dr.Jit should load, by the order in the module docstring.

    Raises
    ------
    LLVMNotFoundError
        If ``DRJIT_LIBLLVM_PATH`` names a missing or too old library, or none >= 16 exists.
    """
    env = os.environ if environ is None else environ
    user = env.get("DRJIT_LIBLLVM_PATH")
    if user:
        v = llvm_version(user)
        if not Path(user).is_file():
            raise LLVMNotFoundError(f"DRJIT_LIBLLVM_PATH={user!r} does not name a file")
        if v is not None and v < MIN_VERSION:
            raise LLVMNotFoundError(
                f"DRJIT_LIBLLVM_PATH={user!r} is libLLVM {v}; Dr.Jit 1.5 needs >= "
                f"{MIN_VERSION} (14 and 15 crash while compiling). Unset it to let rtref "
                "choose, or point it to a newer library."
            )
        return Path(user)
    for dirs in (_pip_dirs(), _system_dirs()):
        best = max((c for d in dirs for c in _candidates(d) if c[0] >= MIN_VERSION),
                   default=None, key=lambda c: c[0])
        if best is not None:
            return best[1]
    raise LLVMNotFoundError(
        f"rtref found no libLLVM >= {MIN_VERSION} for Dr.Jit's CPU backend (versions 14 "
        "and 15 crash). Install one with `pip install karellen-llvm-core` into this "
        "environment, or `apt-get install libllvm19`, or set DRJIT_LIBLLVM_PATH."
    )


def configure() -> Path | None:
    """Choose the library and export it as ``DRJIT_LIBLLVM_PATH``; return its path.

    Does nothing once Dr.Jit is imported (it loaded its libLLVM then);
    :func:`check_loaded` tells whether that one works.
    """
    if "drjit" in sys.modules:
        return None
    path = find_libllvm()
    os.environ["DRJIT_LIBLLVM_PATH"] = str(path)
    return path


def check_loaded(dr) -> None:
    """Refuse to go on with a libLLVM that would crash the first compilation.

    That happens when ``drjit`` (or ``mitsuba``) was imported before ``rtref`` without
    ``DRJIT_LIBLLVM_PATH``: Dr.Jit then picked the newest system library, e.g. 15.
    """
    if not dr.has_backend(dr.JitBackend.LLVM):
        return
    version = dr.detail.llvm_version()
    if version[0] < MIN_VERSION:
        try:
            hint = f"DRJIT_LIBLLVM_PATH={find_libllvm({})}"
        except LLVMNotFoundError as e:
            hint = str(e)
        raise LLVMNotFoundError(
            f"Dr.Jit loaded libLLVM {'.'.join(map(str, version))}, which crashes while "
            f"compiling (it needs >= {MIN_VERSION}). This happens when drjit or mitsuba is "
            f"imported before rtref: import rtref first, or set {hint}"
        )
