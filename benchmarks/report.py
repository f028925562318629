"""Every speed benchmark in one run, written down with the commit and machine they measured.

Usage::

    .venv/bin/python benchmarks/report.py [-o reports/benchmarks.md] [--only NAME,...]

Runs each benchmark script of this folder in its own process, one after another (each
compares rtref with Mitsuba in that same process where it has a Mitsuba row), and writes
their printed figures, unchanged, into one Markdown file headed by the commit (and
whether the checkout had uncommitted changes), the date, the CPU and its vector
extensions, the core count and the Dr.Jit and Mitsuba versions. Timings, and even the
ratios to Mitsuba, depend on the machine (its vector width above all), so a figure is
only compared with figures of the same file. The file
is written only once every benchmark has finished; a benchmark that fails stops the
report with its output and writes nothing.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# name: (script and arguments, what its goals are)
BENCHMARKS = {
    "spheres_scaling": (["spheres_scaling.py"], "N spheres: growth and ratio to Mitsuba"),
    "mesh_scaling": (["mesh_scaling.py"], "meshes of 10^3 to 10^6 triangles"),
    "bvh_traversal": (["bvh_traversal.py"], "work per ray in the BVH, by view"),
    "path_vs_mitsuba": (["path_vs_mitsuba.py"], "path tracer against Mitsuba's path"),
    "whitted_vs_mitsuba": (["whitted_vs_mitsuba.py"], "Whitted against Mitsuba's direct"),
    "photon_startup": (["photon_startup.py"], "start-up, warm kernel cache"),
    "photon_startup_cold": (["photon_startup.py", "--cold"], "start-up, empty kernel cache"),
    "frozen_passes": (["frozen_passes.py"], "frozen against traced passes"),
}


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()


def _cpu() -> str:
    model, flags = platform.processor() or platform.machine(), set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name":
                model = value.strip()
            elif key.strip() == "flags":
                flags = set(value.split())
    except OSError:
        pass
    vector = [f for f in ("avx2", "avx512f") if f in flags]
    return f"{model}, {os.cpu_count()} cores, {' '.join(vector) or 'no AVX2'}"


def _versions() -> str:
    code = ("import rtref, drjit, mitsuba; print(f'Dr.Jit {drjit.__version__}, "
            "Mitsuba {mitsuba.__version__}')")
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, check=True).stdout.strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "reports" / "benchmarks.md")
    ap.add_argument("--only", help="comma-separated names of " + ", ".join(BENCHMARKS))
    args = ap.parse_args(argv)
    names = args.only.split(",") if args.only else list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        ap.error(f"--only: unknown benchmark {', '.join(unknown)}; "
                 f"expected names from {', '.join(BENCHMARKS)}")

    commit = _git("rev-parse", "--short", "HEAD")
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no"))
    head = [
        "# Benchmarks",
        "",
        f"Written by `benchmarks/report.py` at commit {commit}"
        f"{' with uncommitted changes' if dirty else ''}, "
        f"{datetime.date.today().isoformat()}.",
        f"Machine: {_cpu()}; {_versions()}, LLVM backend.",
        "Each section is one benchmark's output, unchanged; its script's docstring says "
        "what it measures and its goals.",
    ]
    sections = []
    for name in names:
        script, what = BENCHMARKS[name]
        print(f"benchmarks/report.py: {name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script[0]),
                              *script[1:]], cwd=ROOT, capture_output=True, text=True)
        took = time.perf_counter() - t0
        if out.returncode != 0:
            sys.stderr.write(out.stdout + out.stderr)
            print(f"benchmarks/report.py: {name} failed (exit {out.returncode}); "
                  f"nothing written", file=sys.stderr)
            return 1
        text = "\n".join(line for line in out.stdout.splitlines()
                         if not line.startswith("WARNING: Location"))
        sections += ["", f"## {name}: {what}", "",
                     f"`{' '.join(['benchmarks/' + script[0], *script[1:]])}`, "
                     f"{took:.0f} s", "", "```", text.rstrip(), "```"]
    args.output.parent.mkdir(parents=True, exist_ok=True)
    # Written whole or not at all: into a temporary file beside it, then renamed.
    with tempfile.NamedTemporaryFile("w", dir=args.output.parent, delete=False,
                                     suffix=".tmp") as f:
        f.write("\n".join(head + sections) + "\n")
    os.replace(f.name, args.output)
    print(f"benchmarks/report.py: wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
