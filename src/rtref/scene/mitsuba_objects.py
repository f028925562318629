"""Pass 2 of the Mitsuba reader: instantiated Mitsuba objects to rtref's description.

Values come from the objects (Mitsuba's defaults applied) through ``mitsuba.traverse``
and the accessors (``world_transform``, ``film().size()``, mesh buffers); the parsed
nodes supply the structure of nested BSDFs, a few properties that objects do not expose
(``max_depth``, ``flip_normals``) and every element's location. The table of what maps
how is in :mod:`rtref.scene.mitsuba_reader`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rtref.scene.description import (
    Background,
    Camera,
    Light,
    Location,
    Object,
    RenderSettings,
    Scene,
    Sphere,
    Surface,
    Transform,
)
from rtref.scene.errors import SceneError
from rtref.scene.meshes import mesh_from_arrays
from rtref.scene.xml_reader import SceneWarning, _warn_if_dark

__all__ = ["INFINITE_DEPTH", "SceneMapper", "fail", "rotation_turns", "similarity"]

INFINITE_DEPTH = 1024  # Mitsuba's max_depth -1: longer paths survive roulette with p < 1e-22
DEFAULT_NEAR_CLIP = 0.01
# rtref local -> Mitsuba camera local: forward +x -> +z, left +y -> +x, up +z -> +y.
_CAMERA_AXES = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


@dataclass
class _Lobes:
    """A BSDF as rtref's mixture: weights, ``kd C`` summed, and where sides differ."""

    kd: float = 0.0
    kd_color: np.ndarray = field(default_factory=lambda: np.zeros(3))
    kr: float = 0.0
    kt: float = 0.0
    ior: float | None = None
    one_sided: bool = False  # an opaque lobe that Mitsuba shades from the front only

    def scaled(self, w: float) -> _Lobes:
        return _Lobes(w * self.kd, w * self.kd_color, w * self.kr, w * self.kt, self.ior,
                      self.one_sided and w > 0)


def _arr(v) -> np.ndarray:
    return np.array(v, dtype=np.float64).ravel()


def _vec(v) -> tuple[float, float, float]:
    a, b, c = (float(x) for x in np.asarray(v).ravel())
    return (a, b, c)


def _rgb(v) -> np.ndarray | None:
    """A constant colour: three channels, or one (a uniform spectrum) broadcast."""
    if v is None:
        return None
    v = _arr(v)
    return np.repeat(v, 3) if v.size == 1 else v


def _matrix(t) -> np.ndarray:
    return np.array(t.matrix, dtype=np.float64).reshape(4, 4)


class SceneMapper:
    """Maps one instantiated ``mitsuba.Scene``; ``scene()`` raises one error for all
    that has no equivalent and warns for what is approximate."""

    def __init__(self, mi, ms, nodes):
        self.mi, self.ms, self.nodes = mi, ms, nodes
        self.problems: list[str] = []
        self.notes: list[str] = []

    def problem(self, index: int | None, what: str) -> None:
        self.problems.append(self.nodes.where(index, what))

    def note(self, index: int | None, what: str) -> None:
        self.notes.append(self.nodes.where(index, what))

    def loc(self, index: int | None) -> Location:
        return self.nodes.location(index)

    def scene(self) -> Scene:
        if not self.ms.sensors():
            fail(self.nodes.name, ["no <sensor>: rtref needs exactly one camera"])
        render = self.settings()
        camera = self.camera()
        objects = [o for sh in self.ms.shapes() if (o := self.shape(sh)) is not None]
        lights, background = self.emitters()
        fail(self.nodes.name, self.problems)
        for n in self.notes:
            warnings.warn(n, SceneWarning, stacklevel=4)
        scene = Scene(objects=objects, lights=lights, background=background, camera=camera,
                      render=render)
        _warn_if_dark(scene, Location(self.nodes.name, 1, 1))
        return scene

    # ---- Sensor, film, sampler, integrator ----

    def settings(self) -> RenderSettings:
        # Without an <integrator>, Mitsuba's load_file renders with path, max_depth -1.
        integrator = self.ms.integrator()
        i = self.nodes.index(integrator) if integrator is not None else None
        props = self.nodes.props[i] if i is not None else {}
        depth = int(props.get("max_depth", -1))
        if props.get("hide_emitters", False):
            self.problem(i, "'hide_emitters' true: rtref's camera always sees emitters")
        if depth == -1:
            depth = INFINITE_DEPTH
        elif depth < 1:
            self.problem(i, f"'max_depth': found {depth}, expected -1 or >= 1")
        sensor = self.ms.sensors()[0]
        film = sensor.film()
        width, height = (int(v) for v in film.size())
        return RenderSettings(width=width, height=height,
                              spp=int(sensor.sampler().sample_count()), integrator="path",
                              max_depth=depth, location=self.loc(i))

    def camera(self) -> Camera:
        sensors = self.ms.sensors()
        sensor = sensors[0]
        i = self.nodes.index(sensor)
        if len(sensors) > 1:
            self.note(i, f"the scene has {len(sensors)} sensors; rtref renders this first "
                         "one, as Mitsuba's render() does")
        p = self.mi.traverse(sensor)
        M = _matrix(p["to_world"])
        rigid = similarity(M[:3, :3])
        if rigid is None or abs(rigid[1] - 1.0) > 1e-5:
            self.problem(i, "'to_world' scales or mirrors the camera; rtref's camera is "
                            "placed by a rotation and a translation only")
            rigid = (np.eye(3), 1.0)
        for k in ("principal_point_offset_x", "principal_point_offset_y"):
            if abs(float(_arr(p[k])[0])) > 0.0:
                self.problem(i, f"'{k}' is not 0; rtref's camera has a centred image")
        fov = float(_arr(p["x_fov"])[0])
        if not 0.0 < fov < 180.0:
            self.problem(i, f"horizontal field of view {fov} degrees, expected in (0, 180)")
        if float(_arr(p["near_clip"])[0]) > DEFAULT_NEAR_CLIP * (1 + 1e-6):
            self.note(i, "'near_clip' is ignored: rtref has no near clipping plane")
        self.film(sensor.film())
        R = rigid[0] @ _CAMERA_AXES
        return Camera(fov=fov, transform=Transform(position=_vec(M[:3, 3]),
                                                   rotate=rotation_turns(R)),
                      location=self.loc(i))

    def film(self, film) -> None:
        i = self.nodes.index(film)
        if (list(film.crop_size()) != list(film.size())
                or any(int(v) for v in film.crop_offset())):
            self.problem(i, "a film crop (crop_offset_x/y, crop_width/height): rtref "
                            "renders the whole image")
        rf = film.rfilter()
        if not (rf.class_name() == "BoxFilter" and abs(rf.radius() - 0.5) < 1e-6):
            j = self.nodes.index(rf)
            self.note(j if j is not None else i,
                      f"reconstruction filter {rf.class_name()} (radius {rf.radius():g}) "
                      "differs from rtref's box filter over one pixel: edges are less "
                      "blurred in rtref's image (use <rfilter type=\"box\"/> for equality)")

    # ---- Shapes ----

    def shape(self, sh) -> Object | None:
        i = self.nodes.index(sh)
        props = self.nodes.props[i] if i is not None else {}
        loc = self.loc(i)
        if props.get("flip_normals", False):
            self.problem(i, "'flip_normals' true is not supported")
        surface, lobes = self.surface(sh.bsdf())
        emitter = sh.emitter()
        if emitter is not None:
            surface.emission = self.color(emitter, "radiance", 1e30)
        if sh.class_name() == "Sphere":
            M = _matrix(self.mi.traverse(sh)["to_world"])
            placed = similarity(M[:3, :3])
            if placed is None:
                self.problem(i, "'to_world' scales a sphere non-uniformly or mirrors it; "
                                "rtref's sphere is round and placed by a rotation")
                return None
            R, r = placed
            obj: Object = Sphere(radius=r, surface=surface, location=loc,
                                 transform=Transform(position=_vec(M[:3, 3]),
                                                     rotate=rotation_turns(R)))
            closed = True
        else:
            if "to_world" in props and np.linalg.det(props["to_world"][:3, :3]) < 0:
                self.problem(i, "'to_world' mirrors the shape (negative determinant): "
                                "Mitsuba's normals then disagree with its winding")
                return None
            obj, closed = self.mesh(sh, props, surface, loc)
        if lobes.one_sided and not closed:
            self.note(i, "Mitsuba's diffuse and conductor are black seen from the back, "
                         "rtref's opaque lobes are two-sided: the renders differ where the "
                         "back of this open shape is seen (wrap the BSDF in twosided)")
        return obj

    def mesh(self, sh, props, surface: Surface, loc: Location):
        P = _arr(sh.vertex_positions_buffer()).reshape(-1, 3)
        F = np.array(sh.faces_buffer(), dtype=np.int64).reshape(-1, 3)
        N = (_arr(sh.vertex_normals_buffer()).reshape(-1, 3) if sh.has_vertex_normals()
             else None)
        UV = (_arr(sh.vertex_texcoords_buffer()).reshape(-1, 2)
              if sh.has_vertex_texcoords() else None)
        name = str(props.get("filename", f"<{sh.class_name()}>"))
        mesh = mesh_from_arrays(P, F, N, UV, smooth=N is not None, file=Path(name),
                                surface=surface, location=loc)
        return mesh, _closed(P, F)

    # ---- BSDFs ----

    def surface(self, bsdf) -> tuple[Surface, _Lobes]:
        i = self.nodes.index(bsdf)
        params = self.mi.traverse(bsdf)
        lobes = self.lobes(i, params, "", False) or _Lobes(kd=1.0, kd_color=np.full(3, 0.5))
        color = lobes.kd_color / lobes.kd if lobes.kd > 0 else np.full(3, 0.8)
        s = Surface(color=_vec(np.clip(color, 0.0, 1.0)), kr=lobes.kr,
                    kt=lobes.kt, ior=lobes.ior if lobes.ior is not None else 1.5,
                    location=self.loc(i))
        if (lobes.kr > 0 or lobes.kt > 0) and lobes.kd > 0 and np.any(color != 1.0):
            self.note(i, "a mirror or dielectric mixed with a non-white diffuse lobe: "
                         "Mitsuba 3.8 - 3.9.1's blendbsdf weights the delta lobe's sample "
                         "with the diffuse value, so Mitsuba's render is tinted; rtref "
                         "renders the mixture")
        return s, lobes

    def lobes(self, i: int | None, params, prefix: str, twosided: bool) -> _Lobes | None:
        """The mixture of BSDF node ``i`` (None: Mitsuba's default diffuse), values read
        from ``params`` (the top BSDF's traverse) under ``prefix``."""
        plugin = self.nodes.plugins[i] if i is not None else "diffuse"

        def value(key: str, default=None):
            k = prefix + key
            return _arr(params[k]) if k in params.keys() else default

        if plugin == "diffuse":
            c = _rgb(value("reflectance.value"))
            if c is None or c.size != 3 or not np.all(np.isfinite(c)) or np.any(c < 0) \
                    or np.any(c > 1):
                self.problem(i, f"'reflectance': found {c}, expected an RGB colour with "
                                "each channel in [0, 1]")
                return None
            return _Lobes(kd=1.0, kd_color=c, one_sided=not twosided and bool(np.any(c > 0)))
        if plugin == "conductor":
            eta, k, r = value("eta.value"), value("k.value"), value("specular_reflectance"
                                                                     ".value")
            if not (eta is not None and np.all(eta == 0) and k is not None and np.all(k == 1)
                    and r is not None and np.all(r == 1)):
                self.problem(i, "only material 'none' with specular_reflectance 1 (a perfect "
                                "mirror) has an rtref equivalent")
                return None
            return _Lobes(kr=1.0, one_sided=not twosided)
        if plugin == "dielectric":
            eta = value("eta")
            bad = [key for key in ("specular_reflectance", "specular_transmittance")
                   if (v := value(key + ".value")) is not None and np.any(v != 1)]
            if bad or twosided or eta is None or not eta[0] > 0:
                self.problem(i, f"{', '.join(bad) or 'twosided'}: rtref's dielectric is a "
                                "plain interface (specular_reflectance and _transmittance "
                                "1), never two-sided")
                return None
            return _Lobes(kt=1.0, ior=float(eta[0]))
        children = [j for j in self.nodes.children[i] if self.nodes.kinds[j] == "BSDF"]
        if plugin == "twosided":
            if len(children) != 1:
                self.problem(i, "two different BSDFs for the two sides: rtref's surfaces "
                                "are the same on both")
                return None
            return self.lobes(children[0], params, prefix + "brdf_0.", True)
        # blendbsdf: (1 - w) bsdf_0 + w bsdf_1
        w = value("weight.value")
        if w is None or w.size != 1 or not 0.0 <= w[0] <= 1.0:
            self.problem(i, "'weight' must be a constant in [0, 1] (rtref's mixture "
                            "weights are not textured)")
            return None
        a, b = (self.lobes(j, params, f"{prefix}bsdf_{n}.", twosided)
                for n, j in enumerate(children))
        if a is None or b is None:
            return None
        a, b = a.scaled(1.0 - w[0]), b.scaled(w[0])
        if a.kt > 0 and b.kt > 0 and a.ior != b.ior:
            self.problem(i, "two dielectrics of different eta: rtref's surface has one")
            return None
        return _Lobes(a.kd + b.kd, a.kd_color + b.kd_color, a.kr + b.kr, a.kt + b.kt,
                      a.ior if a.kt > 0 else b.ior, a.one_sided or b.one_sided)

    # ---- Emitters ----

    def color(self, obj, key: str, top: float) -> tuple[float, float, float]:
        i = self.nodes.index(obj)
        params = self.mi.traverse(obj)
        c = _rgb(params[key + ".value"]) if key + ".value" in params.keys() else None
        if c is None or c.size != 3 or not np.all(np.isfinite(c)) or np.any(c < 0) \
                or np.any(c > top):
            self.problem(i, f"'{key}': found {c}, expected a constant RGB value, each "
                            "channel finite and >= 0")
            return (0.0, 0.0, 0.0)
        return _vec(c)

    def emitters(self) -> tuple[list[Light], Background]:
        lights, background = [], np.zeros(3)
        for e in self.ms.emitters():
            kind, i = e.class_name(), self.nodes.index(e)
            if kind == "PointLight":
                intensity = np.array(self.color(e, "intensity", 1e30))
                m = float(intensity.max())
                position = _arr(self.mi.traverse(e)["position"])
                lights.append(Light(intensity=m,
                                    color=_vec(intensity / m) if m > 0 else (1.0, 1.0, 1.0),
                                    position=_vec(position),
                                    location=self.loc(i)))
            elif kind == "ConstantBackgroundEmitter":
                background = background + np.array(self.color(e, "radiance", 1e30))
        return lights, Background(color=_vec(background), ior=1.0)


def _closed(P: np.ndarray, F: np.ndarray) -> bool:
    """Whether the triangles (positions welded) form closed, consistently wound surfaces:
    each directed edge once, and its reverse once."""
    _, weld = np.unique(P, axis=0, return_inverse=True)
    f = weld.ravel()[F]
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    if np.any(e[:, 0] == e[:, 1]):
        return False
    key = e[:, 0] * (len(P) + 1) + e[:, 1]
    rev = e[:, 1] * (len(P) + 1) + e[:, 0]
    return len(np.unique(key)) == len(key) and bool(np.all(np.isin(rev, key)))


def fail(name: str, problems: list[str]) -> None:
    if problems:
        lines = "\n  ".join(problems)
        raise SceneError(f"{name}: this Mitsuba scene uses what rtref cannot render "
                         f"({len(problems)}):\n  {lines}")


def rotation_turns(R: np.ndarray) -> tuple[float, float, float]:
    """``(x, y, z)`` in fractions of a turn with ``R = Rz(z) Ry(y) Rx(x)`` (scene
    format), for a proper rotation ``R``."""
    cb = math.hypot(R[0, 0], R[1, 0])
    b = math.atan2(-R[2, 0], cb)
    if cb > 1e-9:
        a, c = math.atan2(R[1, 0], R[0, 0]), math.atan2(R[2, 1], R[2, 2])
    else:  # gimbal lock: only a - c (or a + c) is defined; put it all in z
        a, c = math.atan2(-R[0, 1], R[1, 1]), 0.0
    turns = (c / (2.0 * math.pi), b / (2.0 * math.pi), a / (2.0 * math.pi))
    back = Transform(rotate=turns).rotation_matrix()
    if not np.allclose(back, R, atol=1e-6):
        raise AssertionError(f"rotation decomposition failed for {R}")
    return turns


def similarity(M: np.ndarray) -> tuple[np.ndarray, float] | None:
    """``(R, s)`` with ``M = s R``, R a proper rotation, s > 0; None where ``M`` (3x3)
    is no such uniform scaled rotation."""
    if not np.linalg.det(M) > 0.0:
        return None
    s = float(np.linalg.norm(M, axis=0).mean())
    R = M / s
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-5):
        return None
    return R, s

