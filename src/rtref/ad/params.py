"""``rtref.traverse``: a scene's differentiable parameters by name, Mitsuba-style.

::

    params = rtref.traverse(scene)
    key = "redwall.surface.color"
    dr.enable_grad(params[key])
    params.update()                    # checks the new values; the next render uses them
    img = rtref.render(scene, integrator="path", spp=16)
    dr.backward(dr.mean(img))          # or dr.forward(params[key])
    dr.grad(params[key])

Keys are ``<owner>.<what>``, where the owner is the object's ``name`` (unnamed objects:
``<kind>_<index in file order>``; lights: ``light_<index>``):

========================================  =========  =====================================
key                                       type       scene-format meaning
========================================  =========  =====================================
``<object>.surface.color``                Color3f    diffuse colour C (untextured)
``<object>.surface.texture.data``         TensorXf   texels (H, W, 3), linear, top row first
``<object>.surface.emission``             Color3f    emitted radiance (emitting surfaces)
``<object>.surface.specularamount``       Float      k_s (scenes with a Phong lobe)
``<object>.surface.specularexp``          Float      Phong exponent n (likewise)
``<object>.surface.reflection``           Float      k_r (scenes with a mirror lobe)
``<object>.surface.refractionamount``     Float      k_t (scenes with a dielectric)
``<object>.surface.refraction``           Float      interior index of refraction (likewise)
``<light>.intensity``, ``<light>.color``  Float,     point light ``I``, colour
                                          Color3f
``background.color``                      Color3f    environment radiance (if not black)
========================================  =========  =====================================

``k_d = 1 - k_s - k_r - k_t`` follows the weights (rescaled where they sum past 1, as the
reader does). The *structure* of a scene is fixed when it is loaded: a lobe, an emitter or
a texture the scene does not have cannot be switched on through a parameter, because the
kernels are compiled for what the scene contains (``rtref.device.effects``); such keys are absent.

Geometry (positions, radii, heights, rotations, the camera) is not differentiable here:
moving an object moves the edges of its silhouette and its shadows, whose derivative a
plain Monte Carlo estimator misses (visibility discontinuities). rtref refuses such keys
with :class:`ParameterError` rather than return a silently biased gradient.

The parameters hold the values; ``rtref.render`` builds its device scene from them on
every call (:meth:`SceneParameters.apply`), so a render after ``params.update()`` uses the
new values without reloading, and the same compiled kernels (values are not literals).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from rtref.core.backend import Color3f, Float, TensorXf, UInt32, dr
from rtref.device.effects import analyse
from rtref.device.scene import material_rows, texture_of
from rtref.scene.description import CSG, Scene
from rtref.scene.flatten import flatten

GEOMETRY = ("position", "radius", "height", "rotation", "rotate", "transform", "fov",
            "camera")


class ParameterError(KeyError):
    """A key that names no differentiable parameter of the scene (with why)."""

    def __str__(self) -> str:  # KeyError quotes its argument; the message reads better
        return str(self.args[0])


@dataclass
class _Entry:
    kind: str  # "color", "float" or "tensor"
    field: str  # what it sets: a Material field, "texture", "intensity", ...
    rows: list  # material rows (or light indices) it applies to
    value: object  # the current leaf value (what params[key] returns)


def _owner_names(scene: Scene) -> dict[int, str]:
    index = {id(o): i for i, o in enumerate(scene.objects)}
    return {id(o): o.name or f"{type(o).__name__.lower()}_{index[id(o)]}"
            for o in scene.objects}


def _row_owner(scene: Scene, placed, tree: int | None):
    """The object whose ``<surface>`` a material row shows: the primitive itself when
    free or when it has its own surface; else the CSG node that lent it (scene format,
    "a child with no surface takes the CSG node's"), else the tree's root (default)."""
    if tree is None or placed.obj.surface is not None:
        return placed.obj
    for o in scene.objects:
        if isinstance(o, CSG) and o.surface is placed.surface:
            return o
    return [o for o in scene.roots if isinstance(o, CSG)][tree]


class SceneParameters(Mapping):
    """The differentiable parameters of one scene (see the module docstring)."""

    def __init__(self, scene: Scene):
        self._scene = scene
        self._entries: dict[str, _Entry] = {}
        flat = flatten(scene)
        fx = analyse(scene, flat)
        names = _owner_names(scene)
        owners: dict[str, list[int]] = {}
        surf_of: dict[str, object] = {}
        for row, (placed, tree) in enumerate(material_rows(flat)):
            owner = _row_owner(scene, placed, tree)
            owners.setdefault(names[id(owner)], []).append(row)
            surf_of[names[id(owner)]] = placed.surface
        for name, rows in owners.items():
            s = surf_of[name]
            pre = f"{name}.surface."
            if s.texture is not None:
                data = np.flipud(np.asarray(texture_of(s.texture).tensor))  # stored bottom-up
                self._add(pre + "texture.data", "tensor", "texture", rows, TensorXf(data))
            elif fx.diffuse:
                self._add(pre + "color", "color", "color", rows, Color3f(*s.color))
            if s.emission is not None and max(s.emission) > 0:
                self._add(pre + "emission", "color", "emission", rows, Color3f(*s.emission))
            if fx.phong:
                self._add(pre + "specularamount", "float", "ks", rows, s.ks)
                self._add(pre + "specularexp", "float", "exponent", rows, s.exponent)
            if fx.mirror:
                self._add(pre + "reflection", "float", "kr", rows, s.kr)
            if fx.dielectric:
                self._add(pre + "refractionamount", "float", "kt", rows, s.kt)
                self._add(pre + "refraction", "float", "ior", rows, s.ior)
        for i, light in enumerate(scene.lights):
            name = light.name or f"light_{i}"
            self._add(f"{name}.intensity", "float", "intensity", [i], light.intensity)
            self._add(f"{name}.color", "color", "light_color", [i], Color3f(*light.color))
        if fx.background and scene.background.envmap is None:  # a map: not differentiable
            self._add("background.color", "color", "background", [],
                      Color3f(*scene.background.color))
        self._shapes = {k: dr.shape(v.value) for k, v in self._entries.items()}

    def _add(self, key, kind, field, rows, value):
        if kind == "float":
            value = Float(float(value))
        dr.make_opaque(value)  # a value, not a literal: changing it reuses the kernels
        self._entries[key] = _Entry(kind, field, rows, value)

    # ---- Mapping ----

    def __getitem__(self, key: str):
        if key not in self._entries:
            raise self._missing(key)
        return self._entries[key].value

    def __setitem__(self, key: str, value) -> None:
        if key not in self._entries:
            raise self._missing(key)
        e = self._entries[key]
        tp = {"color": Color3f, "float": Float, "tensor": TensorXf}[e.kind]
        if not isinstance(value, tp):
            value = tp(value)
        if dr.shape(value) != self._shapes[key]:
            raise ParameterError(f"parameter {key!r}: found shape {dr.shape(value)}, "
                                 f"expected {self._shapes[key]}")
        if not dr.grad_enabled(value):
            dr.make_opaque(value)  # see _add
        e.value = value

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        rows = "\n".join(f"  {k}: {self._entries[k].kind}" for k in self._entries)
        return f"SceneParameters[\n{rows}\n]"

    def _missing(self, key: str) -> ParameterError:
        what = key.rsplit(".", 1)[-1]
        if what in GEOMETRY or key.split(".", 1)[0] in GEOMETRY:
            return ParameterError(
                f"parameter {key!r}: geometry is not differentiable in rtref (moving an "
                "object moves silhouette and shadow edges, whose derivative a Monte Carlo "
                "estimator without edge sampling or reparameterisation misses); refused "
                "rather than returning a biased gradient")
        return ParameterError(f"no differentiable parameter {key!r}; the scene has: "
                              f"{', '.join(self._entries) or 'none'}")

    # ---- Using the values ----

    def update(self, values: Mapping | None = None) -> None:
        """Take ``values`` (optional, like ``params[k] = v`` for each) and check them:
        finite, colours and weights >= 0, Phong exponent >= 0, index of refraction > 0."""
        for k, v in (values or {}).items():
            self[k] = v
        for key, e in self._entries.items():
            x = np.asarray(dr.detach(e.value), dtype=np.float64)
            low = 1e-6 if e.field == "ior" else 0.0
            if not np.all(np.isfinite(x)) or np.any(x < low):
                raise ParameterError(f"parameter {key!r}: found {x.ravel()[:6]}, expected "
                                     f"finite values >= {low:g}")

    def grad_enabled(self) -> bool:
        return any(dr.grad_enabled(e.value) for e in self._entries.values())

    def leaves(self) -> list:
        return [e.value for e in self._entries.values()]

    def apply(self, dev, values: list | None = None) -> None:
        """Replace the values of device scene ``dev`` by the parameters' (or by
        ``values``, one per key in order: the differentiable render's detached copies).
        The device arrays become functions of those values, so gradients reach them."""
        from rtref.materials.surface import Material, Materials

        vals = dict(zip(self._entries, values if values is not None else self.leaves(),
                        strict=True))
        rows = dev.materials.rows
        fields = {f: getattr(rows, f) for f in Material.__dataclass_fields__}
        intensity = [Color3f(*c) for c in dev.light_intensities]
        light_I = [None] * len(intensity)
        light_C = [None] * len(intensity)
        weights = {}
        for key, e in self._entries.items():
            v = vals[key]
            if e.field in ("color", "emission"):
                fields[e.field] = _scatter(fields[e.field], v, e.rows)
            elif e.field in ("ks", "kr", "kt", "exponent"):
                fields[e.field] = _scatter(fields[e.field], v, e.rows)
                weights.setdefault(tuple(e.rows), {})[e.field] = v
            elif e.field == "ior":
                fields["eta"] = _scatter(fields["eta"], v / dev.outside_ior, e.rows)
            elif e.field == "texture":
                tex = dict(dev.shading.textures)[e.rows[0]]
                # the shape was checked by __setitem__: the texture's own
                tex.set_tensor(TensorXf(dr.gather(Float, v.array, _flip_index(dr.shape(v))),
                                        dr.shape(v)))
            elif e.field == "intensity":
                light_I[e.rows[0]] = v
            elif e.field == "light_color":
                light_C[e.rows[0]] = v
            elif e.field == "background":
                dev.background = v
        # k_d = 1 - k_s - k_r - k_t, the three rescaled where they sum past 1 (the reader's
        # rule), for the rows whose weights are parameters.
        for rows_key, w in weights.items():
            idx = UInt32(list(rows_key))
            ks, kr, kt = (w.get(f, dr.gather(Float, fields[f], idx)) for f in ("ks", "kr", "kt"))
            total = ks + kr + kt
            scale = dr.select(total > 1.0, dr.rcp(total), 1.0)
            for f, x in (("ks", ks), ("kr", kr), ("kt", kt)):
                fields[f] = _scatter(fields[f], x * scale, list(rows_key))
            # Mitsuba's lobes (k_p, k_h, k_g, k_q, k_c) are not parameters; their weights
            # stay.
            others = sum((dr.gather(Float, fields[f], idx)
                          for f in ("kp", "kh", "kg", "kq", "kc")),
                         Float(0.0))
            fields["kd"] = _scatter(fields["kd"], dr.maximum(1.0 - total * scale - others, 0.0),
                                    list(rows_key))
        dev.materials = Materials(Material(**fields))
        for i in range(len(intensity)):
            if light_I[i] is not None:
                intensity[i] = Color3f(light_I[i] * light_C[i])
        if intensity:
            packed = Color3f(*(_concat([c[k] for c in intensity]) for k in range(3)))
            dev.lights = dev.lights.with_intensity(packed)


def _scatter(target, value, rows: list[int]):
    """``target`` with ``value`` written to ``rows``, differentiably in both."""
    out = type(target)(target)  # a copy: the device's own array stays as built
    dr.scatter(out, value, UInt32(rows))
    return out


def _concat(parts: list[Float]) -> Float:
    out = dr.zeros(Float, len(parts))
    for i, p in enumerate(parts):
        dr.scatter(out, p, UInt32(i))
    return out


def _flip_index(shape) -> UInt32:
    """Flat gather indices that turn an (H, W, C) tensor upside down."""
    h, w, c = shape
    idx = np.arange(h * w * c).reshape(h, w, c)[::-1].ravel()
    return UInt32(idx.tolist())


def traverse(scene: Scene) -> SceneParameters:
    """The differentiable parameters of ``scene``; ``rtref.render(scene)`` uses them from
    then on. Calling it again returns the same object."""
    if scene.parameters is None:
        scene.parameters = SceneParameters(scene)
    return scene.parameters
