"""Pass 2 of the Mitsuba reader: instantiated Mitsuba objects to rtref's description.

Values come from the objects (Mitsuba's defaults applied) through ``mitsuba.traverse``
and the accessors (``world_transform``, ``film().size()``, mesh buffers); the parsed
nodes supply the structure of nested BSDFs and instances, a few properties that objects
do not expose (``max_depth``, ``flip_normals``, a bitmap's ``wrap_mode``) and every
element's location. Shapes are in :mod:`rtref.scene.mitsuba_shapes`, BSDFs in
:mod:`rtref.scene.mitsuba_bsdfs`, textures in :mod:`rtref.scene.mitsuba_textures`; the
table of what maps how is the README's "Mitsuba scene files".
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from rtref.scene.description import (
    Background,
    Camera,
    EnvironmentMap,
    FilmCrop,
    Light,
    RenderSettings,
    Scene,
    Transform,
)
from rtref.scene.fov import axis_angle
from rtref.scene.location import Location
from rtref.scene.mitsuba_bsdfs import BsdfMapping
from rtref.scene.mitsuba_shapes import ShapeMapping
from rtref.scene.mitsuba_values import arr, fail, matrix, rgb, rotation_turns, similarity, vec
from rtref.scene.surface import ImageMap
from rtref.scene.xml_reader import SceneWarning, _warn_if_dark

__all__ = ["INFINITE_DEPTH", "SceneMapper", "fail", "rotation_turns", "similarity"]

INFINITE_DEPTH = 1024  # Mitsuba's max_depth -1: longer paths survive roulette with p < 1e-22
DEFAULT_NEAR_CLIP = 0.01
# rtref local -> Mitsuba camera local: forward +x -> +z, left +y -> +x, up +z -> +y.
_CAMERA_AXES = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


class SceneMapper(ShapeMapping, BsdfMapping):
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
        objects = self.objects()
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
        width, height = (int(v) for v in film.crop_size())  # the image: a crop's size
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
        M = matrix(p["to_world"])
        rigid = similarity(M[:3, :3])
        if rigid is None or abs(rigid[1] - 1.0) > 1e-5:
            self.problem(i, "'to_world' scales or mirrors the camera; rtref's camera is "
                            "placed by a rotation and a translation only")
            rigid = (np.eye(3), 1.0)
        for k in ("principal_point_offset_x", "principal_point_offset_y"):
            if abs(float(arr(p[k])[0])) > 0.0:
                self.problem(i, f"'{k}' is not 0; rtref's camera has a centred image")
        fov = float(arr(p["x_fov"])[0])
        if not 0.0 < fov < 180.0:
            self.problem(i, f"horizontal field of view {fov} degrees, expected in (0, 180)")
        if float(arr(p["near_clip"])[0]) > DEFAULT_NEAR_CLIP * (1 + 1e-6):
            self.note(i, "'near_clip' is ignored: rtref has no near clipping plane")
        crop = self.film(sensor.film())
        R = rigid[0] @ _CAMERA_AXES
        # The axis the file fixes (Mitsuba's default x; a focal length is diagonal), its
        # angle from Mitsuba's own horizontal one at the film's shape.
        props = self.nodes.props[i] if i is not None else {}
        axis = str(props.get("fov_axis", "x")).lower() if "fov" in props else "diagonal"
        W, H = (int(v) for v in sensor.film().size())
        return Camera(fov=fov, transform=Transform(position=vec(M[:3, 3]),
                                                   rotate=rotation_turns(R)),
                      location=self.loc(i), crop=crop, fov_axis=axis,
                      axis_fov=axis_angle(fov, axis, W / H))

    def film(self, film) -> FilmCrop | None:
        """The film's crop window (``crop_offset_x/y``, ``crop_width/height``), None for
        the whole film. Mitsuba renders the window's pixels of the full film, whose
        width the field of view spans (``perspective_projection``), as rtref's camera
        does with a :class:`FilmCrop`; a box filter keeps each sample in its pixel, so
        the window's edge pixels equal the full film's."""
        i = self.nodes.index(film)
        (W, H), (w, h), (x, y) = (tuple(int(v) for v in t) for t in (
            film.size(), film.crop_size(), film.crop_offset()))
        crop = None if (w, h, x, y) == (W, H, 0, 0) else FilmCrop(W, H, x, y, w, h)
        rf = film.rfilter()
        if not (rf.class_name() == "BoxFilter" and abs(rf.radius() - 0.5) < 1e-6):
            j = self.nodes.index(rf)
            self.note(j if j is not None else i,
                      f"reconstruction filter {rf.class_name()} (radius {rf.radius():g}) "
                      "differs from rtref's box filter over one pixel: edges are less "
                      "blurred in rtref's image (use <rfilter type=\"box\"/> for equality)")
        return crop

    # ---- Emitters ----

    def color(self, obj, key: str, top: float) -> tuple[float, float, float]:
        i = self.nodes.index(obj)
        params = self.mi.traverse(obj)
        c = rgb(params[key + ".value"]) if key + ".value" in params.keys() else None
        if c is None or c.size != 3 or not np.all(np.isfinite(c)) or np.any(c < 0) \
                or np.any(c > top):
            self.problem(i, f"'{key}': found {c}, expected a constant RGB value, each "
                            "channel finite and >= 0")
            return (0.0, 0.0, 0.0)
        return vec(c)

    def emitters(self) -> tuple[list[Light], Background]:
        """``point``, ``spot`` and ``directional`` as lights; ``constant`` (summed) as the
        background colour, ``envmap`` as its map (:meth:`envmap`); ``area`` emitters are
        their shapes' emission."""
        lights, background = [], np.zeros(3)
        envmap = None
        for e in self.ms.emitters():
            kind, i = e.class_name(), self.nodes.index(e)
            if kind == "PointLight":
                intensity = np.array(self.color(e, "intensity", 1e30))
                m = float(intensity.max())
                position = arr(self.mi.traverse(e)["position"])
                lights.append(Light(intensity=m,
                                    color=vec(intensity / m) if m > 0 else (1.0, 1.0, 1.0),
                                    position=vec(position),
                                    location=self.loc(i)))
            elif kind == "SpotLight":
                lights.append(self.spot(e, i))
            elif kind == "DirectionalEmitter":
                lights.append(self.directional(e, i))
            elif kind == "ConstantBackgroundEmitter":
                background = background + np.array(self.color(e, "radiance", 1e30))
            elif kind == "EnvironmentMapEmitter":  # one at most: Mitsuba refuses two
                envmap = self.envmap(e, i)
        return lights, Background(color=vec(background), ior=1.0,
                                  envmap=envmap)

    def envmap(self, e, i: int) -> EnvironmentMap:
        """Mitsuba's ``envmap``: the texels as Mitsuba holds them (``data``, its halo
        columns dropped: the file decoded as Mitsuba decodes it), ``scale`` and the
        rotation of ``to_world`` (its translation moves nothing at infinity; a scale or
        shear is refused)."""
        p = self.mi.traverse(e)
        data = np.asarray(p["data"], np.float32)
        pixels = np.ascontiguousarray(data[:, 1:-1, :3])
        scale = float(arr(p["scale"])[0])
        M = matrix(p["to_world"])[:3, :3]
        if np.abs(M.T @ M - np.eye(3)).max() > 1e-5:
            self.problem(i, "'to_world' scales or shears the environment map; expected a "
                            "rotation (and a translation, which moves nothing at infinity)")
        if not np.all(np.isfinite(pixels)) or np.any(pixels < 0):
            self.problem(i, "texels below 0 or not finite; expected radiance, each "
                            "channel finite and >= 0")
        if not (np.isfinite(scale) and scale >= 0):
            self.problem(i, f"'scale' {scale:g}; expected a finite number >= 0")
        filename = self.nodes.props[i].get("filename") if i is not None else None
        file = None
        if filename is not None:
            file = Path(self.loc(i).file).absolute().parent / str(filename)
        return EnvironmentMap(pixels=pixels, scale=scale,
                              rotation=tuple(tuple(float(x) for x in r) for r in M),
                              file=file, location=self.loc(i))

    def spot(self, e, i: int) -> Light:
        """Mitsuba's ``spot``: ``intensity`` from the translation of ``to_world`` toward its
        +z, the falloff between ``beam_width`` and ``cutoff_angle`` (degrees). The falloff
        reads the normalised local direction, so a uniformly scaled ``to_world`` is the
        same light. A projected ``texture`` (a ``bitmap`` or ``checkerboard``, read as a
        surface's is) keeps the rotation of ``to_world``, whose x and y axes orient the
        image (``direction_to_uv`` reads ratios of local coordinates: a uniform scale
        changes nothing)."""
        p = self.mi.traverse(e)
        intensity = np.array(self.color(e, "intensity", 1e30))
        m = float(intensity.max())
        M = matrix(p["to_world"])
        rigid = similarity(M[:3, :3])
        if rigid is None:
            self.problem(i, "'to_world' shears, scales unevenly or mirrors the spot "
                            "light; expected a rotation, a uniform scale and a translation")
        texture, rotation = None, None
        if "texture" in self.nodes.refs[i]:
            t = self.nodes.named(i, "texture")
            if not self.is_image(t):
                self.problem(t if t is not None else i, "a spot's 'texture' must be a "
                             "bitmap or a checkerboard")
            else:
                texture = self.bitmap(t, p, "texture.", ImageMap)
            if rigid is not None:
                rotation = tuple(tuple(float(x) for x in r) for r in rigid[0])
        axis = M[:3, 2] / np.linalg.norm(M[:3, 2])
        cutoff, beam = float(arr(p["cutoff_angle"])[0]), float(arr(p["beam_width"])[0])
        if not (0.0 < cutoff <= 180.0 and 0.0 <= beam <= cutoff):
            self.problem(i, f"'cutoff_angle' {cutoff:g} and 'beam_width' {beam:g} degrees: "
                            "expected 0 < cutoff_angle <= 180 and 0 <= beam_width <= "
                            "cutoff_angle")
        if texture is not None and not cutoff < 90.0:
            self.problem(i, f"'cutoff_angle' {cutoff:g} degrees with a 'texture': expected "
                            "below 90 (the image is projected on a plane across the beam)")
        return Light(kind="spot", intensity=m,
                     color=vec(intensity / m) if m > 0 else (1.0, 1.0, 1.0),
                     position=vec(M[:3, 3]), direction=vec(axis), cutoff_angle=cutoff,
                     beam_width=beam, texture=texture, rotation=rotation,
                     location=self.loc(i))

    def directional(self, e, i: int) -> Light:
        """Mitsuba's ``directional``: ``irradiance`` arriving along ``to_world``'s +z (what
        ``direction`` builds). Mitsuba uses that vector unnormalised as the direction
        toward the light, so a ``to_world`` that scales it is refused."""
        p = self.mi.traverse(e)
        irradiance = np.array(self.color(e, "irradiance", 1e30))
        m = float(irradiance.max())
        d = matrix(p["to_world"])[:3, 2]
        if abs(float(np.linalg.norm(d)) - 1.0) > 1e-5:
            self.problem(i, f"'to_world' maps +z to a vector of length "
                            f"{float(np.linalg.norm(d)):.6g}; expected a rotation (length 1)")
        return Light(kind="directional", intensity=m,
                     color=vec(irradiance / m) if m > 0 else (1.0, 1.0, 1.0),
                     direction=vec(d / np.linalg.norm(d)), location=self.loc(i))
