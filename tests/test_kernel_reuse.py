"""Specialise on structure, never on values: scenes that differ only in values, and
renders that differ only in seed, run one compiled kernel (architecture.md)."""

from helpers import at, scene_of, surface
from rtref.backend import dr
from rtref.rendering import render_result
from rtref.scene.description import Plane, Sphere


def _kernel_hashes(scene, **options):
    # render_result clears and reads Dr.Jit's kernel history itself; record around it.
    hashes = []
    original = dr.kernel_history

    def spy():
        h = original()
        hashes.extend(e["hash"] for e in h if str(e["type"]).endswith("JIT"))
        return h

    dr.kernel_history = spy
    try:
        render_result(scene, width=16, height=12, spp=2, **options)
    finally:
        dr.kernel_history = original
    return set(hashes)


def _scene(radius, color, intensity, position):
    return scene_of(
        Sphere(radius=radius, transform=at(*position),
               surface=surface(color=color, specular_amount=0.2)),
        Plane(transform=at(0, 0, -1)), lights=[(intensity, (0, 1, 2))])


def test_values_and_seeds_reuse_the_kernel():
    a = _kernel_hashes(_scene(1.0, (0.8, 0.2, 0.2), 10.0, (5, 0, 0)), seed=0)
    for seed, args in ((1, (0.5, (0.1, 0.9, 0.3), 3.0, (4, 1, 0))),
                       (7, (2.0, (1.0, 1.0, 1.0), 30.0, (9, -1, 1)))):
        assert _kernel_hashes(_scene(*args), seed=seed) == a


def test_structure_changes_the_kernel():
    a = _kernel_hashes(_scene(1.0, (0.8, 0.2, 0.2), 10.0, (5, 0, 0)))
    mirror = scene_of(Sphere(radius=1, transform=at(5, 0, 0), surface=surface(reflection=1)),
                      Plane(transform=at(0, 0, -1)), lights=[(10.0, (0, 1, 2))])
    assert _kernel_hashes(mirror) != a
