"""Specialise on structure, never on values: scenes that differ only in values, and
renders that differ only in seed, sample count or photon count, run the kernels that
were compiled already (architecture.md).

What would make these fail: any per-run number (a seed, a pass's sample count, the
number of photons stored, a kd-tree's depth, a light's power) reaching a kernel as a
Python scalar, which Dr.Jit bakes in as a literal, or a NumPy buffer of chance alignment
read by a kernel (``rtref.core.backend.from_numpy``): the second render then runs a kernel of
a hash the first did not.
"""

from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from helpers import at, scene_of, surface
from rtref.core.backend import Array3f, Color3f, Float, UInt32, dr
from rtref.rendering.render import render_result
from rtref.scene.description import Plane, Sphere


@contextmanager
def recorded_kernels(entries: list | None = None):
    """The hashes of every JIT kernel launched inside the block (a set, filled on exit);
    ``entries``: a list that also receives their kernel history entries.

    The film clears Dr.Jit's kernel history and switches it off when it reads its
    timings, and photon maps are traced before the film starts; so the history stays
    on throughout and every read or clear is recorded first.
    """
    hashes = set()
    history, clear, set_flag = dr.kernel_history, dr.kernel_history_clear, dr.set_flag

    def drain():
        h = history()
        jit = [e for e in h if str(e["type"]).endswith("JIT")]
        hashes.update(e["hash"] for e in jit)
        if entries is not None:
            entries.extend(jit)
        return h

    def keep_on(flag, value):
        set_flag(flag, True if flag == dr.JitFlag.KernelHistory else value)

    set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history, dr.kernel_history_clear, dr.set_flag = drain, drain, keep_on
    try:
        yield hashes
    finally:
        drain()
        dr.kernel_history, dr.kernel_history_clear, dr.set_flag = history, clear, set_flag
        set_flag(dr.JitFlag.KernelHistory, False)


def _kernel_hashes(scene, **options):
    with recorded_kernels() as hashes:
        render_result(scene, width=16, height=12, **{"spp": 2, **options})
    return hashes


def _scene(radius, color, intensity, position):
    return scene_of(
        Sphere(radius=radius, transform=at(*position),
               surface=surface(color=color, ks=0.2)),
        Plane(transform=at(0, 0, -1)), lights=[(intensity, (0, 1, 2))])


def test_values_and_seeds_reuse_the_kernel():
    a = _kernel_hashes(_scene(1.0, (0.8, 0.2, 0.2), 10.0, (5, 0, 0)), seed=0)
    for seed, args in ((1, (0.5, (0.1, 0.9, 0.3), 3.0, (4, 1, 0))),
                       (7, (2.0, (1.0, 1.0, 1.0), 30.0, (9, -1, 1)))):
        assert _kernel_hashes(_scene(*args), seed=seed) == a


def test_structure_changes_the_kernel():
    a = _kernel_hashes(_scene(1.0, (0.8, 0.2, 0.2), 10.0, (5, 0, 0)))
    mirror = scene_of(Sphere(radius=1, transform=at(5, 0, 0), surface=surface(kr=1)),
                      Plane(transform=at(0, 0, -1)), lights=[(10.0, (0, 1, 2))])
    assert _kernel_hashes(mirror) != a


def _caustic_scene():
    # A mirror sphere and a diffuse floor under a point light: every photon map
    # (direct, caustic, indirect) has photons.
    return scene_of(
        Sphere(radius=0.7, transform=at(4, 0, 0), surface=surface(kr=1)),
        Sphere(radius=0.5, transform=at(4, 1.2, -0.5), surface=surface(color=(0.7, 0.6, 0.5))),
        Plane(transform=at(0, 0, -1), surface=surface(color=(0.8, 0.8, 0.8))),
        lights=[(20.0, (2, 0.5, 2))])


# Each integrator's options, and what changes between the two renders: the seed, the
# samples per pixel (both runs several samples per pass), the photon count and the
# photon mappers' (initial) radius.
RUNS = {
    "whitted": ({}, {}),
    "path": ({}, {}),
    "photon": ({"photons": 3000, "radius": 0.3}, {"photons": 4100, "radius": 0.2}),
    "photon-final-gather": ({"photons": 3000, "final_gather": 4},
                            {"photons": 4100, "final_gather": 4}),
    "photon-cone-caustic": ({"photons": 3000, "photon_filter": "cone",
                             "caustic_photons": 2000},
                            {"photons": 4100, "photon_filter": "cone",
                             "caustic_photons": 2500}),
    "sppm": ({"photons": 3000, "radius": 0.3}, {"photons": 4100, "radius": 0.2}),
}


@pytest.mark.parametrize("case", sorted(RUNS))
def test_a_second_render_compiles_nothing(case):
    integrator = case.split("-")[0]
    first, second = RUNS[case]
    scene = _caustic_scene()
    a = _kernel_hashes(scene, integrator=integrator, seed=0, spp=16, **first)
    b = _kernel_hashes(scene, integrator=integrator, seed=5, spp=24, **second)
    assert b <= a, f"{len(b - a)} of {len(b)} kernels are new"


@pytest.mark.parametrize("integrator", ["path", "photon"])
def test_two_samples_then_five_compile_nothing(integrator):
    """The film merges every pass in one kernel, the first and the last too. What would
    make it fail: the last pass's merge fused with the image (a render of two passes
    never runs the merge kernel that one of five does)."""
    scene = _caustic_scene()
    photons = {"photons": 3000} if integrator == "photon" else {}
    a = _kernel_hashes(scene, integrator=integrator, seed=0, spp=2, **photons)
    b = _kernel_hashes(scene, integrator=integrator, seed=1, spp=5, **photons)
    assert b <= a, f"{len(b - a)} of {len(b)} kernels are new"


def test_a_bounce_that_stores_one_photon_runs_the_usual_kernels():
    """The photon tracer's bounces are joined, then the stored photons selected at once.
    What would make it fail: a selection per bounce, whose one stored photon is
    scattered by a kernel of width one (compiled apart, as a scalar)."""
    from rtref.photon.trace import Photons, _concat

    def wavefront(n, stored):
        z = dr.zeros(Float, n) + dr.opaque(Float, 1.0)
        v = Array3f(z, z, z)
        u = dr.zeros(UInt32, n) + dr.opaque(UInt32, 1)
        ph = Photons(v, Color3f(z, z, z), Array3f(z, z, z), Array3f(z, z, z), u, u, u)
        keep = dr.arange(UInt32, n) < dr.opaque(UInt32, stored)
        dr.eval(ph, keep)
        return ph, keep

    hashes = []
    for stored in (3, 1):
        parts = [wavefront(6, 4), wavefront(4, stored)]
        with recorded_kernels() as h:
            out = _concat(parts)
        assert len(out) == 4 + stored
        hashes.append(h)
    assert hashes[1] <= hashes[0], f"{len(hashes[1] - hashes[0])} kernels are new"


def test_numpy_buffers_reach_kernels_aligned():
    # Dr.Jit maps a NumPy buffer as it is and compiles its alignment into the kernel;
    # views at each 4-byte offset of a 64-byte line run one kernel once from_numpy copies them.
    from rtref.core.backend import NUMPY_FLOAT, Float, from_numpy

    big = np.arange(96, dtype=NUMPY_FLOAT)
    kernels = set()
    for offset in range(64 // big.itemsize):
        with recorded_kernels() as hashes:
            dr.eval(from_numpy(Float, big[offset:offset + 32]) * 2.0)
        kernels |= hashes
    assert len(kernels) == 1


@pytest.mark.parametrize("options", [{}, {"final_gather": 2}, {"photon_filter": "cone"}],
                         ids=["photon", "final-gather", "cone"])
def test_the_kernels_do_not_grow_with_k(options):
    """The k-nearest query and the radiance estimate loop over the neighbours
    symbolically: the largest kernel (the eye pass) has as many operations at k = 60 as
    at k = 6. What would make it fail: a loop over the k neighbours or the candidate
    buffer unrolled in Python (the estimate's was: the eye pass had 5070 operations at
    k = 6 and 25045 at k = 60, and took 63 s to compile at k = 50 against 3 s at k = 5
    on scene 10). SPPM has no k (its radius shrinks per pass)."""
    ops = []
    for k in (6, 60):
        entries = []
        with recorded_kernels(entries):
            render_result(_caustic_scene(), width=8, height=6, spp=1, photons=2000,
                          integrator="photon", k=k, **options)
        ops.append(max(e["operation_count"] for e in entries))
    assert ops[0] == ops[1], ops


def test_the_sppm_camera_pass_does_not_grow_with_max_depth():
    """SPPM's camera pass follows delta bounces in a symbolic loop: its kernel has as
    many operations at max_depth 9 as at 3. What would make it fail: the vertices
    unrolled in Python (they were: max_depth copies of the intersection and direct
    light, 23 s of cold compilation on the Cornell box)."""
    ops = []
    for depth in (3, 9):
        entries = []
        with recorded_kernels(entries):
            render_result(_caustic_scene(), width=8, height=6, spp=1, photons=2000,
                          integrator="sppm", max_depth=depth)
        ops.append(max(e["operation_count"] for e in entries))
    assert ops[0] == ops[1], ops


@pytest.mark.parametrize("integrator", ["path", "photon"])
def test_every_pass_runs_one_kernel(integrator):
    """The film's passes run one kernel for the camera rays (the merges of the passes'
    sums are kernels of their own). What would make it fail: the pass fused with a merge
    that differs between the second, middle and last pass (it was: four large kernels,
    each compiled, 15 s of cold compilation for photon mapping on the Cornell box instead
    of 5), or the first pass traced on fresh variable indices, without its rehearsal
    (rtref.rendering.driver.rehearse): the same operations in another order, compiled
    once more."""
    entries = []
    with recorded_kernels(entries):
        render_result(_caustic_scene(), width=8, height=6, spp=8, photons=2000,
                      integrator=integrator)
    big = max(e["operation_count"] for e in entries)
    passes = [e["hash"] for e in entries if e["operation_count"] > big // 2]
    assert len(passes) == 8 and len(set(passes)) == 1, passes


def test_a_grey_scene_runs_one_pass_kernel():
    """A scene whose estimate is grey (the white furnace under Whitted: one variable in
    all three channels). What would make it fail: the passes' carried sums handed on as
    they come out (the next pass then reads fewer arrays, and passes one, two and the
    rest compiled three kernels, which a warm cache missed when only the sample count
    changed)."""
    entries = []
    scene = scene_of(Sphere(radius=1.0, transform=at(3, 0, 0), surface=surface()),
                     background=(1.0, 1.0, 1.0))
    with recorded_kernels(entries):
        render_result(scene, width=8, height=6, spp=4, integrator="whitted")
    big = max(e["operation_count"] for e in entries)
    passes = [e["hash"] for e in entries if e["operation_count"] > big // 2]
    assert len(passes) == 4 and len(set(passes)) == 1, passes


def test_every_sppm_pass_runs_one_camera_kernel():
    """SPPM's own pass loop: the camera pass (its largest kernel) is one kernel in every
    pass. What would make it fail: the first pass without its rehearsal (see above), or
    a value of the first pass (the initial radius, zero statistics) as a literal."""
    entries = []
    with recorded_kernels(entries):
        render_result(_caustic_scene(), width=8, height=6, spp=6, photons=2000,
                      integrator="sppm")
    big = max(e["operation_count"] for e in entries)
    passes = [e["hash"] for e in entries if e["operation_count"] == big]
    assert len(passes) == 6 and len(set(passes)) == 1, passes


@pytest.mark.parametrize("integrator", ["path", "whitted", "photon"])
def test_a_second_render_of_a_mesh_compiles_nothing(integrator):
    """The same through the BVH (the Cornell box of meshes: more triangles than the
    unrolled loop takes): another seed, sample and photon count reuse every kernel."""
    import rtref

    scene = rtref.load(Path(__file__).parent.parent / "scenes/meshes/cornell-mesh.xml")
    opts = dict(integrator=integrator)
    a = _kernel_hashes(scene, seed=0, spp=4, photons=3000, **opts)
    b = _kernel_hashes(scene, seed=5, spp=8, photons=4100, **opts)
    assert b <= a, f"{len(b - a)} of {len(b)} kernels are new"


def _other_values(scene):
    """``scene`` with other colours, and other weights at the ends of its textured
    mixtures, of the same structure."""
    import copy

    s = copy.deepcopy(scene)
    for o in s.objects:
        mix = o.surface.mix
        for x in (o.surface, *((mix.at0, mix.at1) if mix is not None else ())):
            x.color = tuple(0.9 * c for c in x.color)
            if mix is not None and x is not o.surface and 0 < x.kg:
                x.kg *= 0.9  # the rest goes to k_d, a weight the mixture has already
    return s


@pytest.mark.parametrize("name", ["textured-weights", "textured-roughness", "one-sided"])
@pytest.mark.parametrize("integrator", ["path", "photon"])
def test_a_second_render_of_textured_weights_compiles_nothing(name, integrator):
    """Textured mixture weights and roughness, one-sided surfaces (Mitsuba files): the
    ends' weights and colours and a surface's sidedness are values, so other ones, and
    another seed, sample and photon count, reuse every kernel. What would make it
    fail: a weight or colour of either end reaching the kernel as a literal."""
    import warnings

    import rtref

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = rtref.load(Path(__file__).parent.parent / f"scenes/mitsuba/{name}.xml")
    opts = dict(integrator=integrator)
    a = _kernel_hashes(scene, seed=0, spp=4, photons=3000, **opts)
    b = _kernel_hashes(_other_values(scene), seed=5, spp=8, photons=4100, **opts)
    assert b <= a, f"{len(b - a)} of {len(b)} kernels are new"
