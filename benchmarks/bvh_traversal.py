"""Where a ray's time goes in the BVH: iterations per ray, SIMD packets, traversal order.

Usage::

    .venv/bin/python benchmarks/bvh_traversal.py [--triangles 1000000]
        [--views=-x,+x,+y,-z] [--width 512] [--height 384] [--simulate 1000] [--rows]

The scene of ``benchmarks/mesh_scaling.py`` (a closed displaced sphere), seen from each
of ``--views`` (its ``VIEWS``: a camera 4 units out on that axis, looking at the
centre). Per view, three sets of rays, a lane a pixel in the order of rtref's passes
(:func:`rtref.device.camera.lane_pixels`: squares of 4 x 4 pixels; ``--rows``: row by
row): the camera's rays through the pixel centres (``closest``), and from each camera
hit one ray in a uniform direction of the outer hemisphere, traced for its closest hit
(``bounce``) and as a shadow ray to infinity (``shadow``, any hit). Printed per set:

- ``ns/ray``: wall time of the query over the rays (the shortest of three), kernel
  included, on Dr.Jit's LLVM backend;
- ``steps``: iterations of the traversal loop per ray (one box test or one triangle
  test each), the mean over rays;
- ``lanes busy``: a SIMD packet (``--packet`` lanes; default 16 with AVX-512, else 8)
  runs until its last lane is done: the rays' steps over the packets' iterations times
  their width (packets with a ray in the set; a lane without one waits);
- with ``--simulate N``: on N of the rays, the box tests of this traversal (a fixed
  order: the lower child along the split axis first, skip links) against a stack that
  visits the nearer child first (pbrt's and Embree's order), both run on the host over
  the same tree (float64, Moller-Trumbore), with the host's step counts beside the
  kernel's as a check of the model.

What to read from it: the kernel is bound by its gathers and its packets' idle lanes,
and the fixed order costs box tests only where rays run against it (the camera on +x).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def _packet_width() -> int:
    try:
        flags = next(line for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("flags"))
    except (OSError, StopIteration):
        return 8
    return 16 if "avx512f" in flags.split() else 8


def _scene(folder: Path, ply: str, view: str):
    from mesh_scaling import scene_xml

    import rtref

    xml = folder / f"view{view}.xml"
    xml.write_text(scene_xml(ply, view))
    return rtref.load(xml)


class _Queries:
    """The triangle group's BVH queries of a device scene, with their step counts."""

    def __init__(self, dev):
        self.geo = dev.geometry
        self.k = next(k for k, g in enumerate(self.geo.groups) if g.kind == "triangle")
        self.group, self.bvh = self.geo.groups[self.k], self.geo.bvh[self.k]

    def steps(self, ray, active, shadow: bool):
        from rtref.core.backend import dr

        hit = self.geo._slot_hit(self.group, self.bvh, ray, self.group.ray_data(ray))
        if shadow:
            return self.bvh.any_hit(ray, active, lambda s, m: hit(s, m, ray.tmax)[2],
                                    "bench.any", count=True)[1]

        def consider(t, slot, m):
            t_hit, _, found = hit(slot, m, t)
            return dr.select(found & m, t_hit, t)

        return self.bvh.closest(ray, active, dr.select(active, ray.tmax, 0.0), lambda t: t,
                                consider, "bench.closest", count=True)[1]

    def timed(self, ray, active, shadow: bool) -> float:
        from rtref.core.backend import dr

        times = []
        for _ in range(4):
            t0 = time.perf_counter()
            out = self.geo.occluded(ray, active) if shadow else self.geo.intersect(ray,
                                                                                 active).t
            dr.eval(out)
            dr.sync_thread()
            times.append(time.perf_counter() - t0)
        return min(times[1:]) / dr.width(ray)  # the first compiles


def _rays(dev, width: int, height: int, rows: bool, seed: int = 1):
    """Camera rays through pixel centres, a lane a pixel in the passes' order (row by
    row where ``rows``); the bounce rays from their hits."""
    from rtref.core.backend import Array2f, Array3f, Bool, Float, UInt32, dr
    from rtref.device.camera import lane_pixels
    from rtref.geometry.ray import Ray, offset_origin

    i = dr.arange(UInt32, width * height)
    x, y = (i % width, i // width) if rows else lane_pixels(i, width, height)
    scale = dev.camera.width / width  # the device camera's pixels are coarser
    film = Array2f((Float(x) + 0.5) * scale, (Float(y) + 0.5) * scale)
    cam = dev.camera.ray(film)
    hit = dev.geometry.intersect(cam, Bool(True))
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(3, width * height))
    w /= np.linalg.norm(w, axis=0)
    w = Array3f(*(Float(c) for c in w))
    w = dr.select(dr.dot(w, hit.n) < 0, -w, w)
    o = offset_origin(hit.p, hit.n, w)
    dr.eval(cam, hit.valid, o, w)
    return cam, Ray(o, w, Float(np.inf)), Ray(o, w, Float(3.0e38)), hit.valid


def _busy(steps: np.ndarray, live: np.ndarray, width: int) -> float:
    n = len(steps) // width * width
    per, mine = steps[:n].reshape(-1, width), live[:n].reshape(-1, width)
    used = mine.any(axis=1)
    return (per * mine)[used].sum() / (width * per[used].max(axis=1).sum())


def _sample(rays, live: np.ndarray, n: int):
    """``n`` of the rays in ``live``, evenly spaced: origins, directions, lanes."""
    keep = np.flatnonzero(live)
    pick = keep[np.linspace(0, len(keep) - 1, min(n, len(keep))).astype(int)]
    o, d = (np.broadcast_to(np.asarray(a, np.float64).T, (len(live), 3))[pick]
            for a in (rays.o, rays.d))  # the camera's origin is one value
    return o, d, pick


class _HostModel:
    """The same tree on the host: the kernel's fixed order and a nearer-first stack."""

    def __init__(self, bvh, group):
        h = bvh.host
        self.lo, self.hi = h.lo.astype(np.float64), h.hi.astype(np.float64)
        self.miss, self.first, self.count = (h.miss.astype(np.int64), h.first.astype(np.int64),
                                             h.count.astype(np.int64))
        self.order = h.order.astype(np.int64)
        self.p = [np.asarray(getattr(group, f), np.float64).T for f in ("p0", "p1", "p2")]

    def _box(self, i, o, inv, best):
        t0, t1 = (self.lo[i] - o) * inv, (self.hi[i] - o) * inv
        near, far = np.max(np.minimum(t0, t1)), np.min(np.maximum(t0, t1))
        return near <= far and far > 0 and near < best, near

    def _tri(self, k, o, d):
        a, b, c = (p[k] for p in self.p)
        e1, e2 = b - a, c - a
        q = np.cross(d, e2)
        det = e1 @ q
        if det == 0:
            return np.inf
        s = o - a
        r = np.cross(s, e1)
        u, v, t = s @ q / det, d @ r / det, e2 @ r / det
        return t if u >= 0 and v >= 0 and u + v <= 1 and t > 0 else np.inf

    def _leaf(self, node, o, d, best, shadow):
        tests = 0
        for s in range(self.first[node], self.first[node] + self.count[node]):
            tests += 1
            best = min(best, self._tri(self.order[s], o, d))
            if shadow and best < np.inf:
                break
        return best, tests

    def fixed(self, o, d, shadow):
        inv, node, best, boxes, steps = 1 / d, 0, np.inf, 0, 0
        while node != 0xFFFFFFFF and not (shadow and best < np.inf):
            boxes += 1
            hit, _ = self._box(node, o, inv, best)
            if hit and self.count[node]:
                best, tests = self._leaf(node, o, d, best, shadow)
                steps += tests  # the box test shares an iteration with the first slot
                node = self.miss[node]
            else:
                steps += 1
                node = node + 1 if hit else self.miss[node]
        return boxes, steps

    def nearer_first(self, o, d, shadow):
        inv, best, boxes = 1 / d, np.inf, 1
        hit, near = self._box(0, o, inv, best)
        stack = [(0, near)] if hit else []
        while stack and not (shadow and best < np.inf):
            node, near = stack.pop()
            while near < best:
                if self.count[node]:
                    best = self._leaf(node, o, d, best, shadow)[0]
                    break
                kids = node + 1, self.miss[node + 1]
                boxes += 2
                (ha, na), (hb, nb) = (self._box(k, o, inv, best) for k in kids)
                if ha and hb:
                    (node, near), far = sorted(((kids[0], na), (kids[1], nb)),
                                               key=lambda x: x[1])
                    stack.append(far)
                elif ha or hb:
                    node, near = (kids[0], na) if ha else (kids[1], nb)
                else:
                    break
        return boxes


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, default=1000000)
    ap.add_argument("--views", default="-x,+x,+y,-z")
    ap.add_argument("--width", type=int, default=512)
    ap.add_argument("--height", type=int, default=384)
    ap.add_argument("--simulate", type=int, default=1000)
    ap.add_argument("--packet", type=int, default=_packet_width())
    ap.add_argument("--rows", action="store_true",
                    help="lanes row by row, the passes' order before squares of pixels")
    args = ap.parse_args(argv)

    from mesh_scaling import _make_meshes

    import rtref  # noqa: F401 (before Dr.Jit)
    from rtref.core.backend import Bool
    from rtref.device.scene import build

    mm = _make_meshes()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        v, f, n = mm.displaced_sphere(mm.sphere_n(args.triangles))
        mm.write_ply(folder / "sphere.ply", v, f, n)
        print(f"{len(f)} triangles, {args.width} x {args.height} camera rays, packets of "
              f"{args.packet} lanes")
        model = None
        for view in args.views.split(","):
            dev = build(_scene(folder, "sphere.ply", view), 128, 96)
            q = _Queries(dev)
            model = model or (_HostModel(q.bvh, q.group) if args.simulate else None)
            cam, bounce, shadow, valid = _rays(dev, args.width, args.height, args.rows)
            for name, rays, active, is_shadow in (("closest", cam, Bool(True), False),
                                                  ("bounce", bounce, valid, False),
                                                  ("shadow", shadow, valid, True)):
                steps = np.asarray(q.steps(rays, active, is_shadow), np.int64)
                live = (np.asarray(valid) if name != "closest"
                        else np.ones(len(steps), bool))
                line = (f"view {view:>2} {name:>7}: {1e9 * q.timed(rays, active, is_shadow):6.1f}"
                        f" ns/ray, steps {steps[live].mean():5.1f}, lanes busy "
                        f"{100 * _busy(steps, live, args.packet):3.0f} %")
                if model is not None:
                    o, d, pick = _sample(rays, live, args.simulate)
                    fixed = np.array([model.fixed(o[j], d[j], is_shadow) for j in range(len(o))])
                    near = [model.nearer_first(o[j], d[j], is_shadow) for j in range(len(o))]
                    line += (f"; host ({len(o)} rays): steps {fixed[:, 1].mean():5.1f} "
                             f"(kernel {steps[pick].mean():5.1f}), box tests fixed order "
                             f"{fixed[:, 0].mean():5.1f}, nearer first "
                             f"{statistics.mean(near):5.1f}")
                print(line, flush=True)


if __name__ == "__main__":
    main()
