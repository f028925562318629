"""CSG: a membership oracle over random trees, the degenerate cases, and closed forms."""

import math

import numpy as np
import pytest

from helpers import at, render_np, scene_of, surface
from rtref.core.backend import Array3f, Bool, Float
from rtref.device.scene import build
from rtref.geometry.ray import Ray
from rtref.scene.description import CSG, Cylinder, Plane, Sphere, Transform

# ---- An independent point-membership oracle (NumPy, the set definition) ----


def inside_leaf(obj, R, t, p):
    q = (p - t) @ R  # R^T (p - t) for row vectors
    if isinstance(obj, Sphere):
        return np.einsum("ij,ij->i", q, q) <= obj.radius**2
    if isinstance(obj, Plane):
        return q[:, 2] <= 0
    return (q[:, 0] ** 2 + q[:, 1] ** 2 <= obj.radius**2) & (np.abs(q[:, 2]) <= obj.height / 2)


def inside(obj, p, R=None, t=None):
    R = np.eye(3) if R is None else R
    t = np.zeros(3) if t is None else t
    R2 = R @ obj.transform.rotation_matrix()
    t2 = R @ np.asarray(obj.transform.position, float) + t
    if not isinstance(obj, CSG):
        return inside_leaf(obj, R2, t2, p)
    a, b = inside(obj.left_obj, p, R2, t2), inside(obj.right_obj, p, R2, t2)
    return {"union": a | b, "intersection": a & b, "difference": a & ~b}[obj.op]


def csg(op, a, b, **kw):
    return CSG(op=op, left_obj=a, right_obj=b, **kw)


def random_tree(rng, depth, top=True):
    if depth == 0 or (not top and rng.random() < 0.25):
        kind = rng.choice(["sphere", "sphere", "cylinder", "plane"])
        tr = Transform(position=tuple(rng.uniform(-1, 1, 3)), rotate=tuple(rng.uniform(0, 1, 3)))
        if kind == "sphere":
            return Sphere(radius=float(rng.uniform(0.4, 1.2)), transform=tr)
        if kind == "cylinder":
            return Cylinder(radius=float(rng.uniform(0.3, 0.9)),
                            height=float(rng.uniform(0.5, 2)), transform=tr)
        return Plane(transform=tr)
    op = rng.choice(["union", "intersection", "difference"])
    tr = Transform(position=tuple(rng.uniform(-0.3, 0.3, 3)), rotate=tuple(rng.uniform(0, 1, 3)))
    return csg(op, random_tree(rng, depth - 1, False), random_tree(rng, depth - 1, False),
               transform=tr)


def geometry(root):
    # Only the tree's root is listed: children referenced by a CSG node are not roots.
    return build(scene_of(root), 4, 4).geometry


def rays(rng, n):
    o = rng.normal(size=(n, 3)) * 4
    target = rng.uniform(-1, 1, size=(n, 3))
    d = target - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return o, d


def to_ray(o, d):
    return Ray(Array3f(*(Float(np.ascontiguousarray(o[:, i])) for i in range(3))),
               Array3f(*(Float(np.ascontiguousarray(d[:, i])) for i in range(3))),
               Float(np.full(len(o), np.inf)))


def boundaries(g, ray):
    """Per ray: the sorted finite boundary parameters and whether each is an entry."""
    (solid,) = g.solids
    evs = solid.events(g.groups, ray)
    t = np.stack([np.asarray(e.t) for e in evs], 1)
    b = np.stack([np.asarray(e.boundary) for e in evs], 1)
    ent = np.stack([np.asarray(e.entering) for e in evs], 1)
    return t, b, ent


def check_against_oracle(root, rng, n_rays=400) -> int:
    """Every boundary the renderer reports is a membership change of the set definition,
    no change is missed (dense samples away from the boundaries), and the first hit is
    the first boundary past the origin. Returns the number of boundaries checked."""
    g = geometry(root)
    o, d = rays(rng, n_rays)
    ray = to_ray(o, d)
    t, b, ent = boundaries(g, ray)
    hit = g.intersect(ray, Bool(True))
    ht, hv = np.asarray(hit.t), np.asarray(hit.valid)
    eps = 1e-3
    checked = 0
    dense_all = np.linspace(-8, 8, 1601)
    for r in range(len(o)):
        # Distinct finite boundaries (coincident events counted once; infinite endpoints
        # of half-spaces are events but never boundaries in (0, tmax)).
        ts = np.unique(t[r][b[r] & np.isfinite(t[r])])
        # Between consecutive boundaries membership is constant; across each it flips.
        if len(ts):
            probes = np.concatenate([[ts[0] - 1], (ts[:-1] + ts[1:]) / 2, [ts[-1] + 1]])
            ins = inside(root, o[r] + probes[:, None] * d[r])
            assert np.all(ins[:-1] != ins[1:]), (r, ts, ins)
            # The entering flags agree: entered where the solid is inside just after.
            for e in np.nonzero(b[r] & np.isfinite(t[r]))[0]:
                assert ent[r][e] == ins[np.searchsorted(ts, t[r][e]) + 1]
        else:
            ins = inside(root, o[r][None] + 0 * d[r][None])
        # No membership change is missed.
        away = np.min(np.abs(dense_all[:, None] - ts[None, :]), axis=1, initial=1) > eps
        dense = dense_all[away]
        expect = inside(root, o[r] + dense[:, None] * d[r])
        assert np.array_equal(expect, ins[np.searchsorted(ts, dense)]), r
        # The first hit is the first boundary past the origin.
        ahead = ts[ts > 0]
        assert hv[r] == (len(ahead) > 0)
        if len(ahead):
            assert ht[r] == pytest.approx(ahead[0], abs=1e-5)
        checked += len(ts)
    return checked


@pytest.mark.parametrize("seed", range(12))
def test_random_trees_against_the_membership_oracle(seed):
    rng = np.random.default_rng(seed)
    for _ in range(20):  # redraw trees that happen to be empty where the rays go
        root = random_tree(rng, depth=int(rng.integers(1, 5)))
        if check_against_oracle(root, rng) > 50:
            return
    pytest.fail("no non-trivial tree drawn")


def test_eight_deep_nesting_against_the_oracle():
    rng = np.random.default_rng(99)
    root = Sphere(radius=1.5)
    for level in range(8):
        cutter = Sphere(radius=0.5, transform=Transform(position=tuple(rng.uniform(-1, 1, 3))))
        root = csg(["difference", "union", "intersection"][level % 3], root, cutter)
    assert geometry(root).solids[0].depth == 8
    assert check_against_oracle(root, rng, 300) > 100


def first_hit(root, o, d):
    g = geometry(root)
    hit = g.intersect(Ray(Array3f(*o), Array3f(*d), Float(math.inf)), Bool(True))
    return bool(hit.valid[0]), float(hit.t[0]), np.array([hit.n[i][0] for i in range(3)])


A = Sphere(radius=1, transform=at(5, 0, 0))


@pytest.mark.parametrize("op", ["union", "intersection"])
def test_a_op_a_is_a(op):
    valid, t, n = first_hit(csg(op, A, Sphere(radius=1, transform=at(5, 0, 0))),
                            (0, 0.3, 0), (1, 0, 0))
    assert valid and t == pytest.approx(5 - math.sqrt(1 - 0.09), abs=1e-6)
    assert n[0] < 0


def test_a_minus_a_is_empty():
    a2 = Sphere(radius=1, transform=at(5, 0, 0))
    for y in (0.0, 0.3, 0.99):
        assert first_hit(csg("difference", A, a2), (0, y, 0), (1, 0, 0))[0] is False


def test_a_shared_child_referenced_twice():
    # The same object as both operands (one description object, two leaves).
    valid, t, _ = first_hit(csg("union", A, A), (0, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(4)
    assert first_hit(csg("difference", A, A), (0, 0, 0), (1, 0, 0))[0] is False


def test_touching_boxes_union_has_no_inner_face():
    def box(x0):
        # The slab x0 <= x <= x0 + 1 (two half-spaces), limited in y and z.
        lo = Plane(transform=at(x0, 0, 0, rotate=(0, -0.25, 0)))  # normal -x: x >= x0
        hi = Plane(transform=at(x0 + 1, 0, 0, rotate=(0, 0.25, 0)))  # normal +x: x <= x0+1
        return csg("intersection", lo, hi)

    u = csg("union", box(3), box(4))
    valid, t, n = first_hit(u, (0, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(3) and n == pytest.approx([-1, 0, 0], abs=1e-6)
    # From inside the first box, the next boundary is the far face of the second.
    valid, t, n = first_hit(u, (3.5, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(1.5) and n == pytest.approx([1, 0, 0], abs=1e-6)


def test_box_from_six_planes_and_box_minus_sphere():
    faces = [((0.5, 0, 0), (0, 0.25, 0)), ((-0.5, 0, 0), (0, -0.25, 0)),
             ((0, 0.5, 0), (-0.25, 0, 0)), ((0, -0.5, 0), (0.25, 0, 0)),
             ((0, 0, 0.5), (0, 0, 0)), ((0, 0, -0.5), (0.5, 0, 0))]
    planes = [Plane(transform=Transform(position=p, rotate=r)) for p, r in faces]
    box = planes[0]
    for p in planes[1:]:
        box = csg("intersection", box, p)
    box = CSG(op=box.op, left_obj=box.left_obj, right_obj=box.right_obj, transform=at(5, 0, 0))
    valid, t, n = first_hit(box, (0, 0.2, 0.1), (1, 0, 0))
    assert valid and t == pytest.approx(4.5) and n == pytest.approx([-1, 0, 0], abs=1e-6)
    valid, t, n = first_hit(box, (5, 0, 3), (0, 0, -1))
    assert valid and t == pytest.approx(2.5) and n == pytest.approx([0, 0, 1], abs=1e-6)
    # A sphere scooped out of the -x face: the ray enters the dent's far wall, and the
    # normal there faces into the cutter, out of the result.
    dent = Sphere(radius=0.3, transform=at(4.5, 0, 0))
    die = csg("difference", box, dent, transform=Transform())
    valid, t, n = first_hit(die, (0, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(4.8, abs=1e-5) and n == pytest.approx([-1, 0, 0])


def test_tangent_spheres_and_grazing_seam():
    a = Sphere(radius=1, transform=at(5, -1, 0))
    b = Sphere(radius=1, transform=at(5, 1, 0))
    u = csg("union", a, b)
    # Through the tangent point along the seam: the spheres touch at (5, 0, 0) only.
    valid, t, _ = first_hit(u, (0, 0, 0), (1, 0, 0))
    assert not valid or t == pytest.approx(5, abs=1e-3)
    valid, t, _ = first_hit(u, (0, 0.5, 0), (1, 0, 0))
    assert valid and t == pytest.approx(5 - math.sqrt(0.75), abs=1e-5)


def test_ray_from_inside_a_csg_solid_finds_the_exit():
    lens = csg("intersection", Sphere(radius=2, transform=at(1.5, 0, 0)),
               Sphere(radius=2, transform=at(-1.5, 0, 0)))
    valid, t, n = first_hit(lens, (0, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(0.5) and n == pytest.approx([1, 0, 0], abs=1e-6)


def test_hemisphere_from_sphere_minus_plane():
    hemi = csg("difference", Sphere(radius=1, transform=at(5, 0, 0)),
               Plane(transform=at(5, 0, 0)))  # keeps z >= 0
    valid, t, n = first_hit(hemi, (5, 0, -5), (0, 0, 1))
    assert valid and t == pytest.approx(5) and n == pytest.approx([0, 0, -1], abs=1e-6)
    valid, t, n = first_hit(hemi, (5, 0, 5), (0, 0, -1))
    assert valid and t == pytest.approx(4) and n == pytest.approx([0, 0, 1], abs=1e-6)


def test_lens_silhouette_has_the_analytic_radius():
    R, dx = 2.0, 1.5
    lens = csg("intersection", Sphere(radius=R, transform=at(5 + dx, 0, 0)),
               Sphere(radius=R, transform=at(5 - dx, 0, 0)))
    rim = math.sqrt(R * R - dx * dx)
    assert first_hit(lens, (0, rim - 1e-3, 0), (1, 0, 0))[0] is True
    assert first_hit(lens, (0, rim + 1e-3, 0), (1, 0, 0))[0] is False


def test_difference_hole_shows_the_cutters_colour():
    red, blue = (1, 0, 0), (0, 0, 1)
    body = Sphere(radius=1, transform=at(5, 0, 0), surface=surface(color=red))
    cutter = Sphere(radius=0.6, transform=at(4.2, 0, 0), surface=surface(color=blue))
    s = scene_of(csg("difference", body, cutter), lights=[(10.0, (0, 0, 0))])
    img = render_np(s, width=33, height=33, aa="none")
    centre = img[16, 16]
    assert centre[2] > 0 and centre[0] == 0  # the hole's wall is the cutter's surface
    assert img[16, 9][0] > 0 and img[16, 9][2] == 0  # the rim is the body's


def test_glass_lens_conserves_energy():
    lens = csg("intersection", Sphere(radius=2, transform=at(4.5, 0, 0)),
               Sphere(radius=2, transform=at(1.5, 0, 0)),
               surface=surface(kt=1.0, ior=1.5))
    s = scene_of(lens, background=(1, 1, 1))
    img = render_np(s, integrator="whitted", width=33, height=33, aa="none", max_depth=32)
    assert img.max() <= 1 + 1e-4 and img.min() >= 0.98


def test_child_surfaces_fall_back_to_the_node_then_the_default():
    node_surface = surface(color=(0, 1, 0))
    own = Sphere(radius=1, transform=at(5, 0.6, 0), surface=surface(color=(1, 0, 0)))
    bare = Sphere(radius=1, transform=at(5, -0.6, 0))
    s = scene_of(csg("union", own, bare, surface=node_surface), lights=[(20.0, (0, 0, 0))])
    img = render_np(s, width=41, height=21, aa="none")
    left, right = img[10, 12], img[10, 28]  # +y is the image's left
    assert left[0] > 0 and left[1] == 0 and right[1] > 0 and right[0] == 0


@pytest.mark.parametrize("name,left,right", [
    ("5-csg-union", 2, 0), ("6-csg-intersection", 0, 2)])
def test_report_scenes_show_their_colours(name, left, right):
    """Scene 5: blue on the left; scene 6: red on the left, blue on the right."""
    from pathlib import Path

    import rtref

    path = Path(__file__).parent.parent / "scenes" / f"{name}.xml"
    img = render_np(rtref.load(path), width=64, height=48, aa="none")
    lit = img.sum(axis=2) > 0.2
    cols = np.nonzero(lit.any(axis=0))[0]
    # The outer fifths of the object's extent.
    a, b = cols.min() + (cols.max() - cols.min()) // 5, cols.max() - (cols.max() - cols.min()) // 5
    lhs, rhs = img[:, :a][lit[:, :a]].mean(0), img[:, b:][lit[:, b:]].mean(0)
    assert lhs[left] > lhs[right] and rhs[right] > rhs[left]


def test_difference_scene_hole_is_blue():
    from pathlib import Path

    import rtref

    path = Path(__file__).parent.parent / "scenes" / "7-csg-difference.xml"
    img = render_np(rtref.load(path), width=64, height=48, aa="none")
    blue = (img[..., 2] > 2 * img[..., 0]) & (img[..., 2] > 0.1)
    red = (img[..., 0] > 2 * img[..., 2]) & (img[..., 0] > 0.1)
    assert blue.sum() > 200 and red.sum() > 100
