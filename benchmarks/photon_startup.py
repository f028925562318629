"""How fast a render starts: wall time, kernel compilation and new cached kernels.

Usage::

    .venv/bin/python benchmarks/photon_startup.py [--rows NAME,...] [--cold] [--sweep]

Each row is one render in a fresh process, as a user's command would be, after a
warm-up render of the same scene at another seed in another process (so a warm cache
holds whatever the scene's structure needs; a kernel compiled again means some per-run
value, or a buffer's alignment, reached it).
Printed per row: the render's wall time (device build, photon passes and film), the
seconds Dr.Jit spent compiling (codegen + backend, from its kernel history), the kernels
it launched, and how many of those the warm-up had not (from the kernels' hashes; files
added to the cache folder would also count other jobs' kernels). ``--cold``: every
process gets an empty cache folder instead (compilation from scratch; no warm-up).
``--sweep``: instead of the rows, every scene in ``scenes/`` (and ``meshes/``,
``mitsuba/``) with Whitted, path, photon and SPPM, the warm-up at another seed, sample
count and photon count than the timed render; it prints the largest compile time and
the rows that compiled a kernel their warm-up had not. Goals: warm, under 0.1 s and no
new kernels everywhere; cold, under 5 s everywhere.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CORNELL = "scenes/11-cornell-area.xml"
CAUSTIC = "scenes/10-photon-caustic.xml"

# name: (scene, options); the timed render uses seed 1, the warm-up seed 0.
ROWS = {
    "default-path": ("scenes/default.xml", {}),
    "caustic-1spp": (CAUSTIC, {"spp": 1}),
    "caustic-4spp": (CAUSTIC, {"spp": 4}),
    "caustic-defaults": (CAUSTIC, {}),
    "cornell-photon": (CORNELL, {"integrator": "photon", "spp": 8, "photons": 100_000}),
    "cornell-sppm": (CORNELL, {"integrator": "sppm", "spp": 8, "photons": 100_000}),
    "cornell-fg4": (CORNELL, {"integrator": "photon", "spp": 1, "width": 16, "height": 12,
                              "photons": 10_000, "final_gather": 4}),
    "cornell-fg8": (CORNELL, {"integrator": "photon", "spp": 1, "width": 16, "height": 12,
                              "photons": 10_000, "final_gather": 8}),
    "cornell-fg32": (CORNELL, {"integrator": "photon", "spp": 1, "width": 16, "height": 12,
                               "photons": 10_000, "final_gather": 32}),
    "cornell-k50": (CORNELL, {"integrator": "photon", "spp": 1, "photons": 200_000,
                              "k": 50}),
    "cornell-k100": (CORNELL, {"integrator": "photon", "spp": 1, "photons": 200_000,
                               "k": 100}),
    "cornell-k200": (CORNELL, {"integrator": "photon", "spp": 1, "photons": 200_000,
                               "k": 200}),
    "cornell-256-4spp": (CORNELL, {"integrator": "photon", "width": 256, "height": 192,
                                   "spp": 4, "photons": 200_000}),
    "cornell-fg64": (CORNELL, {"integrator": "photon", "width": 256, "height": 192,
                               "spp": 4, "final_gather": 64}),
}

CHILD = r"""
import json, sys, time
import rtref
from rtref.core.backend import dr
from rtref.rendering.render import render_result

scene_path, options, seed = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3])
scene = rtref.load(scene_path)
compile_s, kernels, hashes = 0.0, 0, set()
history, clear, set_flag = dr.kernel_history, dr.kernel_history_clear, dr.set_flag

def drain():
    global compile_s, kernels
    h = history()
    for e in h:
        if str(e["type"]).endswith("JIT"):
            compile_s += (e.get("codegen_time", 0) + e.get("backend_time", 0)) / 1e3
            kernels += 1
            hashes.add(e["hash"])
    return h

def keep_on(flag, value):
    set_flag(flag, True if flag == dr.JitFlag.KernelHistory else value)

set_flag(dr.JitFlag.KernelHistory, True)
dr.kernel_history, dr.kernel_history_clear, dr.set_flag = drain, drain, keep_on
t0 = time.perf_counter()
r = render_result(scene, seed=seed, **options)
wall = time.perf_counter() - t0
drain()
print(json.dumps({"wall": wall, "compile": compile_s, "kernels": kernels,
                  "execute": r.film.timing.execute, "hashes": sorted(hashes)}))
"""


def run_row(scene: str, options: dict, cold: bool, warm_options: dict | None = None) -> dict:
    """One row: ``options`` rendered at seed 1 in a fresh process, after a warm-up
    render at seed 0 with ``warm_options`` (default: the same) in another (unless
    ``cold``)."""
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as tmp:
        home = Path(tmp) if cold else Path(env.get("HOME", str(Path.home())))
        env["HOME"] = str(home)  # Dr.Jit keeps its kernel cache in $HOME/.drjit

        def child(seed, opts):
            out = subprocess.run(
                [sys.executable, "-c", CHILD, str(ROOT / scene), json.dumps(opts),
                 str(seed)], env=env, capture_output=True, text=True, cwd=ROOT)
            if out.returncode:
                lines = out.stderr.strip().splitlines() or ["(no message)"]
                raise RuntimeError(lines[-1])
            # The last line of JSON (a scene's loader may print before it).
            rows = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
            if not rows:
                raise RuntimeError(f"no result printed: {out.stdout.strip()[-200:]!r}")
            return json.loads(rows[-1])

        warm = set() if cold else set(child(0, warm_options or options)["hashes"])
        row = child(1, options)
        row["new"] = len(set(row["hashes"]) - warm)
    return row


SWEEP_INTEGRATORS = ("whitted", "path", "photon", "sppm")


def sweep(cold: bool) -> None:
    """Every scene of ``scenes/`` (with ``meshes/`` and ``mitsuba/``) with every
    integrator, at 64 x 48 (compilation does not depend on the size): warm, the timed
    render has another seed, sample count and photon count than its warm-up."""
    paths = sorted(ROOT.glob("scenes/*.xml")) + sorted(ROOT.glob("scenes/meshes/*.xml")) + \
        sorted(ROOT.glob("scenes/mitsuba/*.xml"))
    print(f"{'scene':34s} {'integrator':10s} {'compile s':>10s} {'kernels':>8s} {'new':>5s}")
    worst, new_rows, refused = (0.0, ""), [], 0
    for path in paths:
        scene = str(path.relative_to(ROOT))
        for integrator in SWEEP_INTEGRATORS:
            photon = integrator in ("photon", "sppm")
            opts = {"integrator": integrator, "width": 64, "height": 48, "spp": 4,
                    **({"photons": 20_000} if photon else {})}
            warm = {**opts, "spp": 2, **({"photons": 10_000} if photon else {})}
            name = path.relative_to(ROOT / "scenes").as_posix()
            try:
                r = run_row(scene, opts, cold, warm)
            except RuntimeError as e:
                refused += 1
                print(f"{name:34s} {integrator:10s} refused: {str(e)[:70]}", flush=True)
                continue
            print(f"{name:34s} {integrator:10s} {r['compile']:10.2f} {r['kernels']:8d} "
                  f"{r['new']:5d}", flush=True)
            worst = max(worst, (r["compile"], f"{name} {integrator}"))
            if r["new"] and not cold:
                new_rows.append(f"{name} {integrator}")
    print(f"\nlargest compile time: {worst[0]:.2f} s ({worst[1]}); refused: {refused}")
    if not cold:
        print(f"rows with new kernels: {len(new_rows)} {new_rows}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", default=",".join(ROWS), help="comma-separated row names")
    ap.add_argument("--cold", action="store_true", help="an empty kernel cache per row")
    ap.add_argument("--sweep", action="store_true",
                    help="every scene with every integrator instead of the rows")
    args = ap.parse_args(argv)
    if args.sweep:
        sweep(args.cold)
        return 0
    print(f"{'row':18s} {'wall s':>8s} {'compile s':>10s} {'execute s':>10s} "
          f"{'kernels':>8s} {'new':>5s}")
    for name in args.rows.split(","):
        scene, options = ROWS[name]
        r = run_row(scene, options, args.cold)
        print(f"{name:18s} {r['wall']:8.2f} {r['compile']:10.2f} {r['execute']:10.2f} "
              f"{r['kernels']:8d} {r['new']:5d}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
