"""Names in a scene file: each used once (objects and lights share them), every CSG
node linked to the objects its ``left`` and ``right`` name, and no CSG node reaching
itself through them. Every failure is a located :class:`SceneError`."""

from __future__ import annotations

from rtref.scene.description import CSG, Light, Mesh, Object, Scene
from rtref.scene.errors import SceneError, show


def resolve_names(scene: Scene) -> None:
    """Check names are unique, link every CSG node to its children, refuse cycles.

    Lights share the namespace with objects, so that a name identifies one thing in
    ``rtref.traverse`` keys and in messages.
    """
    named: dict[str, Object | Light] = {}
    items = sorted((*scene.objects, *scene.lights),
                   key=lambda o: (o.location.line, o.location.column))
    for item in items:
        if item.name is None:
            continue
        first = named.setdefault(item.name, item)
        if first is not item:
            raise SceneError(f"<{_tag(item)}> attribute 'name': found '{show(item.name)}',"
                             f" expected a name not used before (<{_tag(first)}> at "
                             f"{first.location} has it)", item.location)
    csgs = [o for o in scene.objects if isinstance(o, CSG)]
    for node in csgs:
        for side in ("left", "right"):
            name = getattr(node, side)
            target = named.get(name)
            if not isinstance(target, Object):
                known = [n for n, o in named.items() if isinstance(o, Object)]
                listed = ", ".join(f"'{show(n, 20)}'" for n in known[:10])
                listed += ", ..." if len(known) > 10 else ""
                hint = " (that is a light)" if target is not None else ""
                raise SceneError(f"<{node.op}> attribute '{side}': found '{show(name)}'"
                                 f"{hint}, expected the name of an object in this file "
                                 f"(named objects: {listed or 'none'})", node.location)
            if isinstance(target, Mesh):
                raise SceneError(f"<{node.op}> attribute '{side}': found '{show(name)}', "
                                 f"a <mesh> (at {target.location}), expected a solid: a "
                                 "mesh is a surface and cannot be a CSG operand",
                                 node.location)
            setattr(node, f"{side}_obj", target)
    _refuse_cycles(csgs)


def _tag(item: Object | Light) -> str:
    if isinstance(item, CSG):
        return item.op
    return type(item).__name__.lower()


def _refuse_cycles(csgs: list[CSG]) -> None:
    """Depth-first search over the CSG references; a back edge is a cycle.

    Iterative, so that a long (legal) chain of nested CSG nodes cannot exhaust Python's
    recursion limit.
    """
    state: dict[int, int] = {}  # id -> 1 while on the current path, 2 once finished
    for start in csgs:
        if id(start) in state:
            continue
        state[id(start)] = 1
        stack = [(start, iter(("left", "right")))]
        while stack:
            node, sides = stack[-1]
            side = next(sides, None)
            if side is None:
                state[id(node)] = 2
                stack.pop()
                continue
            child = getattr(node, f"{side}_obj")
            if not isinstance(child, CSG):
                continue
            if state.get(id(child)) == 1:
                path = [n for n, _ in stack]
                cycle = [n.name or "?" for n in (*path[path.index(child):], child)]
                if len(cycle) > 9:  # a long cycle would drown the message
                    cycle = [*cycle[:4], "...", *cycle[-4:]]
                raise SceneError(f"<{node.op}> attribute '{side}': found "
                                 f"'{show(getattr(node, side))}', expected a name that does "
                                 f"not lead back to this node (cycle: {' -> '.join(cycle)})",
                                 node.location)
            if id(child) not in state:
                state[id(child)] = 1
                stack.append((child, iter(("left", "right"))))
