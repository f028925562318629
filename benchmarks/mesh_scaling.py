"""Cost of a mesh as its triangles grow: rtref against Mitsuba 3 on the same scene, in
one run.

Usage::

    .venv/bin/python benchmarks/mesh_scaling.py [--triangles 1000,100000,1000000]
        [--width 128] [--height 96] [--spp 16] [--max-depth 4] [--repeats 3]
        [--view=-x]

The scene: the closed displaced sphere of ``scenes/make_meshes.py`` (written to a
temporary folder as a binary PLY), diffuse, smooth, under a uniform white environment,
seen whole by the camera from ``--view`` (:data:`VIEWS`); the path tracer at ``--max-
depth``. Mitsuba renders the converted scene (``rtref.to_mitsuba``: its ``ply`` shape of
the same triangles, Embree on the CPU) with ``path`` at the same size, samples and
depth.

Printed per triangle count: the PLY load (``rtref.load``), the device build (the BVH's
build included), rtref's device memory per triangle (the triangle group's arrays and the
BVH's nodes), rtref's kernel compile time (the first render's, from Dr.Jit's kernel
history), and the median time per sample of ``--repeats`` renders of each renderer, with
their ratio; last, each one's growth from the fewest triangles to the most.

Goals: growth from 10^3 to 10^6 triangles at most 2.5 times, or no worse than
Mitsuba's own; at 10^6 at most 3 times Mitsuba's time per sample; BVH build of 10^6
triangles under 2 s; under 150 bytes per triangle; compile time independent of the count.
"""

from __future__ import annotations

import argparse
import importlib.util
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Where the camera stands (4 units out on an axis, looking at the centre): position and
# rotation (fractions of a turn). The BVH's fixed order of children (lower first along
# the split axis) is the nearer-first order for rays running up an axis, so a view
# changes its camera rays' work (``benchmarks/bvh_traversal.py``).
VIEWS = {
    "-x": ((-4, 0, 0), (0, 0, 0)),
    "+x": ((4, 0, 0), (0, 0, 0.5)),
    "-y": ((0, -4, 0), (0, 0, 0.25)),
    "+y": ((0, 4, 0), (0, 0, -0.25)),
    "-z": ((0, 0, -4), (0, -0.25, 0)),
    "+z": ((0, 0, 4), (0, 0.25, 0)),
}

SCENE = """<scene>
  <camera fov="40"><position x="{x}" y="{y}" z="{z}"/><rotate x="{rx}" y="{ry}" z="{rz}"/></camera>
  <background><color r="1" g="1" b="1"/></background>
  <mesh file="{file}"><surface><color r="0.7" g="0.6" b="0.5"/></surface></mesh>
</scene>
"""


def scene_xml(ply: str, view: str = "-x") -> str:
    """The benchmark's scene around the mesh file ``ply``, seen from ``view``."""
    (x, y, z), (rx, ry, rz) = VIEWS[view]
    return SCENE.format(file=ply, x=x, y=y, z=z, rx=rx, ry=ry, rz=rz)


def _make_meshes():
    spec = importlib.util.spec_from_file_location("make_meshes", ROOT / "scenes/make_meshes.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _rtref(scene, opts: dict, repeats: int) -> dict:
    import drjit as dr
    from _timing import time_per_sample

    from rtref.device.scene import build
    from rtref.rendering.render import render_result

    t0 = time.perf_counter()
    dev = build(scene, opts["width"], opts["height"])
    dr.eval()
    dr.sync_thread()
    build_s = time.perf_counter() - t0
    k = next(k for k, g in enumerate(dev.geometry.groups) if g.kind == "triangle")
    g, bvh = dev.geometry.groups[k], dev.geometry.bvh[k]
    nbytes = g.device_bytes() + (bvh.device_bytes() if bvh is not None else 0)
    # The BVH's own build (the goal's figure), apart from the rest of the device build:
    # the shortest of two, as other work on the machine only ever adds time.
    from rtref.geometry.bvh_build import build_host

    lo, hi = g.bounds(g.count)
    bvh_s = []
    for _ in range(2):
        t0 = time.perf_counter()
        build_host(lo, hi)
        bvh_s.append(time.perf_counter() - t0)
    compile_s = render_result(scene, seed=0, **opts).film.timing.compile
    size = {k: v for k, v in opts.items() if k not in ("width", "height")}
    ns = 1e9 * time_per_sample(scene, opts["width"], opts["height"], repeats, **size)
    return {"build": build_s, "bvh": min(bvh_s), "bytes": nbytes / g.count,
            "compile": compile_s, "ns": ns}


def _mitsuba(scene, opts: dict, repeats: int) -> dict:
    import mitsuba as mi
    from _timing import mitsuba_time_per_sample

    import rtref

    mi.set_variant("llvm_ad_rgb")
    d = rtref.to_mitsuba(scene, integrator="path", spp=opts["spp"], width=opts["width"],
                         height=opts["height"], max_depth=opts["max_depth"])
    return {"ns": 1e9 * mitsuba_time_per_sample(mi.load_dict(d), opts["spp"], repeats)}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", default="1000,100000,1000000")
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--max-depth", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--view", choices=sorted(VIEWS), default="-x",
                    help="the camera's side of the mesh (default -x; write --view=+x)")
    args = ap.parse_args(argv)

    import rtref

    mm = _make_meshes()
    opts = dict(integrator="path", width=args.width, height=args.height, spp=args.spp,
                max_depth=args.max_depth)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for target in (int(x) for x in args.triangles.split(",")):
            v, f, n = mm.displaced_sphere(mm.sphere_n(target))
            ply = Path(tmp) / f"sphere-{len(f)}.ply"
            mm.write_ply(ply, v, f, n)
            xml = Path(tmp) / f"sphere-{len(f)}.xml"
            xml.write_text(scene_xml(ply.name, args.view))
            t0 = time.perf_counter()
            scene = rtref.load(xml)
            load_s = time.perf_counter() - t0
            r = _rtref(scene, opts, args.repeats)
            m = _mitsuba(scene, opts, args.repeats)
            rows.append((len(f), load_s, r, m))
            print(f"{len(f):>9} triangles: load {load_s:.2f} s, build {r['build']:.2f} s "
                  f"(BVH {r['bvh']:.2f} s), "
                  f"{r['bytes']:.0f} B/triangle, compile {r['compile']:.2f} s; rtref "
                  f"{r['ns']:.0f} ns/sample, Mitsuba {m['ns']:.0f}, ratio "
                  f"{r['ns'] / m['ns']:.2f}", flush=True)
    (n0, _, r0, m0), (n1, _, r1, m1) = rows[0], rows[-1]
    print(f"growth {n0} -> {n1} triangles: rtref {r1['ns'] / r0['ns']:.2f}x, Mitsuba "
          f"{m1['ns'] / m0['ns']:.2f}x (goal: rtref <= 2.5x or <= Mitsuba's)")


if __name__ == "__main__":
    main()
