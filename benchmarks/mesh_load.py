"""Loading a mesh file: a scene with a 10^6-triangle binary PLY loads in seconds.

    python benchmarks/mesh_load.py [--triangles 1000000] [--repeats 3]

Writes the closed displaced sphere of ``scenes/make_meshes.py`` into a temporary folder
(binary PLY with vertex normals, and the same mesh as OBJ), then prints the time to
import trimesh (once per process), to read each file with ``rtref.scene.meshes``
(shortest of ``--repeats``), to load a scene that uses it (``rtref.load``, which reads,
checks and keeps the arrays) and to flatten it (world vertices and bounds). The goal:
"seconds, not tens of seconds" for the 10^6-triangle PLY (a pure-Python reader takes
about 10 s).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scenes"))

import make_meshes  # noqa: E402

GOAL_SECONDS = 3.0  # "seconds, not tens of seconds"


def shortest(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--triangles", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    import trimesh.exchange.obj  # noqa: F401
    import trimesh.exchange.ply  # noqa: F401
    t_import = time.perf_counter() - t0

    import rtref
    from rtref.scene.flatten import flatten
    from rtref.scene.meshes import read_mesh

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        v, f, n = make_meshes.displaced_sphere(make_meshes.sphere_n(args.triangles))
        ply = folder / "sphere.ply"
        make_meshes.write_ply(ply, v, f, normals=n)
        obj = folder / "sphere.obj"
        with open(obj, "w") as out:
            out.write("".join(f"v {a:.9g} {b:.9g} {c:.9g}\n" for a, b, c in v))
            out.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
        scene_file = folder / "scene.xml"
        scene_file.write_text('<scene><camera/><light int="1"><position x="-2"/></light>'
                              '<mesh file="sphere.ply"><position x="4"/></mesh></scene>')
        print(f"mesh: {len(f)} triangles, {len(v)} vertices; PLY {ply.stat().st_size / 1e6:.1f}"
              f" MB, OBJ {obj.stat().st_size / 1e6:.1f} MB")
        print(f"import trimesh (once per process):   {t_import:7.3f} s")
        t_ply = shortest(lambda: read_mesh(ply), args.repeats)
        print(f"read_mesh, binary PLY:               {t_ply:7.3f} s")
        t_obj = shortest(lambda: read_mesh(obj), max(1, args.repeats // 2))
        print(f"read_mesh, OBJ (text):               {t_obj:7.3f} s")
        t_load = shortest(lambda: rtref.load(scene_file), args.repeats)
        print(f"rtref.load of a scene with the PLY:  {t_load:7.3f} s")
        scene = rtref.load(scene_file)
        t_flat = shortest(lambda: flatten(scene).bounds, args.repeats)
        print(f"flatten (world vertices, bounds):    {t_flat:7.3f} s")
        total = t_import + t_load
        verdict = "met" if total < GOAL_SECONDS else "NOT met"
        print(f"goal: first load (import + rtref.load) under {GOAL_SECONDS:g} s: "
              f"{total:.2f} s, {verdict}")


if __name__ == "__main__":
    main()
