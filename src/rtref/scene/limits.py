"""Limits of what rtref can render, checked before anything is built.

The scene format allows these scenes (they load); the renderer refuses them with a
located :class:`SceneError` instead of running out of time or stack.
"""

from __future__ import annotations

from rtref.scene.description import CSG, Scene
from rtref.scene.errors import SceneError, show

# Leaves (primitives, counted with multiplicity) of one CSG tree at most. Each ray tests
# all 2N entry/exit events of a tree against all N leaves in one unrolled kernel
# (rtref.geometry.csg), so compile time grows like N^2 to N^3: 16 leaves 0.9 s, 32 leaves
# 9 s, 64 leaves 150 s on the project's CPU. Above this a scene would never finish; the
# scenes in scenes/ use at most 12.
MAX_CSG_LEAVES = 64


def check_csg_size(scene: Scene) -> None:
    """Refuse a CSG tree with more than ``MAX_CSG_LEAVES`` leaves.

    An object used by two nodes is two leaves, so a chain of ``union(d_k, d_k)`` doubles
    at each step: 30 nodes made 2^29 leaves (the "billion laughs" of CSG, found by
    ``rtref.robustness.fuzz``), and a chain 3000 deep exhausted Python's recursion limit
    where the tree is expanded. The counts are memoised over the reference graph and
    computed without recursion (the loader refused cycles), so neither can happen.
    The format lets CSG nest to any depth, so the loader reads such a scene; this is
    the renderer's limit, checked with the other resource limits
    (``rtref.rendering.options.resolve_options``), before the tree is expanded.
    """
    count: dict[int, int] = {}
    for start in (o for o in scene.objects if isinstance(o, CSG)):
        stack = [start]
        while stack:
            node = stack[-1]
            if id(node) in count:
                stack.pop()
                continue
            kids = [c for c in (node.left_obj, node.right_obj)
                    if isinstance(c, CSG) and id(c) not in count]
            if kids:
                stack.extend(kids)
                continue
            stack.pop()
            n = sum(count[id(c)] if isinstance(c, CSG) else 1
                    for c in (node.left_obj, node.right_obj))
            count[id(node)] = n
            if n > MAX_CSG_LEAVES:
                raise SceneError(
                    f"<{node.op}> '{show(node.name or '?')}': its tree has {n} primitives (an "
                    f"object used twice counts twice), expected at most {MAX_CSG_LEAVES}: "
                    "every ray tests each of them against all the others", node.location)
