"""The machine a render ran on, and the versions behind it: what a report and a job record
state so that figures can be compared with what produced them."""

from __future__ import annotations

import functools
import os
import platform
import subprocess
import sys
from pathlib import Path

__all__ = ["machine_info", "this_machine"]


def machine_info() -> dict:
    """CPU, cores, memory, OS and the versions of Python, Dr.Jit, Mitsuba and rtref,
    and the git commit of the checkout (if it is one)."""
    import drjit

    import rtref

    info = {"python": sys.version.split()[0], "platform": platform.platform(),
            "machine": platform.machine(), "cores": os.cpu_count(),
            "drjit": drjit.__version__, "rtref": getattr(rtref, "__version__", "?")}
    try:
        import mitsuba

        info["mitsuba"] = mitsuba.__version__
    except ImportError:  # pragma: no cover - a dependency
        info["mitsuba"] = "not installed"
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info["cpu"] = cpu or "unknown"
    try:
        pages = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        info["memory_gib"] = round(pages / 2**30, 1)
    except (ValueError, OSError, AttributeError):
        pass
    root = Path(__file__).resolve().parents[3]  # the checkout, where src/rtref is one
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        if out.returncode == 0:
            info["git_commit"] = out.stdout.strip()
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain"],
                                   capture_output=True, text=True, timeout=10)
            info["git_dirty"] = bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    return info


@functools.cache
def this_machine() -> dict:
    """:func:`machine_info` once per process (a job record states it; the commit is the
    one at the process's start, as the checkout may move during a long run)."""
    return machine_info()
