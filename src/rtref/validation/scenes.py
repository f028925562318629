"""The suite's scenes: the project's ``scenes/`` by name, scenes from XML text, and the
Mitsuba reference of a project scene at the suite's budget.

Each scene loaded here remembers where it came from (:mod:`rtref.validation.sources`),
so that its renders can be jobs.

The reference is shared through ``ctx.cache[("matrix-ref", name)] = (scene, reference,
max_depth)``: the cross-renderer matrix stores the one it renders there (with every
light path class of the scene), and a section that needs a scene's reference when the
matrix did not run renders Mitsuba's ``path`` here.
"""

from __future__ import annotations

from pathlib import Path

from rtref.validation.context import Context
from rtref.validation.sources import remember

__all__ = ["SCENES", "load_scene", "loads_scene", "scene_reference"]

SCENES = Path(__file__).resolve().parents[3] / "scenes"


def load_scene(name: str):
    """The project's scene ``scenes/<name>.xml``."""
    import rtref

    path = SCENES / f"{name}.xml"
    return remember(rtref.load(path), str(path), None)


def loads_scene(xml: str):
    """A scene from XML text (:func:`rtref.loads`)."""
    import rtref

    return remember(rtref.loads(xml), None, xml)


def scene_reference(ctx: Context, name: str):
    """``(scene, reference, max_depth)``: the matrix's Mitsuba reference, rendered here
    if the matrix did not run."""
    hit = ctx.cache.get(("matrix-ref", name))
    if hit is not None:
        return hit
    from rtref.rendering.options import resolve_options

    scene = load_scene(name)
    b = ctx.budget
    depth = resolve_options(scene).max_depth
    ref = ctx.mitsuba(scene, name, b.width, b.height, b.ref_spp, b.ref_replicas, depth)
    ctx.cache[("matrix-ref", name)] = (scene, ref, depth)
    return ctx.cache[("matrix-ref", name)]
