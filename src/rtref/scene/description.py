"""The scene description: plain Python data, independent of Dr.Jit.

Everything the XML reader (or a Python user) says about a scene lives here or in the two
modules this builds on: a surface's appearance (the mixture and its images) in
:mod:`rtref.scene.surface`, and the source location that each element carries, so that
later stages can still report errors precisely, in :mod:`rtref.scene.location`.
Values are in the units of ``shared/spec/scene-format.md``: lengths in scene units,
rotations in fractions of a full turn, colours linear Rec. 709 RGB.

The device scene (``rtref.device.scene``) is built from this and never the other way round;
the Mitsuba converter reads the same objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rtref.scene.fov import horizontal_fov
from rtref.scene.location import Location
from rtref.scene.mitsuba_materials import Vec3
from rtref.scene.surface import ImageMap, Surface

__all__ = ["Background", "CSG", "Camera", "Cylinder", "EnvironmentMap", "FilmCrop",
           "LIGHT_KINDS", "Light", "Mesh", "Object", "Plane", "RenderSettings", "Scene",
           "Sphere", "Transform", "Vec3"]


@dataclass
class Transform:
    """``p_parent = R p_local + position`` with ``R = Rz(z) Ry(y) Rx(x)``.

    ``rotate`` holds fractions of a full turn (1.0 = 360 degrees); each rotation is
    right-handed about the parent's fixed axes (``Rz(0.25)`` maps +x to +y).
    """

    position: Vec3 = (0.0, 0.0, 0.0)
    rotate: Vec3 = (0.0, 0.0, 0.0)

    def rotation_matrix(self) -> np.ndarray:
        """The 3x3 rotation R (float64)."""
        ax, ay, az = (2.0 * math.pi * a for a in self.rotate)
        cx, sx, cy, sy, cz, sz = (math.cos(ax), math.sin(ax), math.cos(ay),
                                  math.sin(ay), math.cos(az), math.sin(az))
        rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        return rz @ ry @ rx

    def matrix(self) -> np.ndarray:
        """The 4x4 affine matrix of this transform (float64)."""
        m = np.eye(4)
        m[:3, :3] = self.rotation_matrix()
        m[:3, 3] = self.position
        return m


@dataclass
class Object:
    """Base of every object: a closed solid with a name, a transform and a surface.

    ``surface`` is None where the file gave none; ``rtref.scene.resolve`` decides what
    such an object shows (the enclosing CSG node's surface, else the default).
    """

    name: str | None = None
    transform: Transform = field(default_factory=Transform)
    surface: Surface | None = None
    location: Location = field(default_factory=Location)


@dataclass
class Sphere(Object):
    """A sphere of ``radius`` centred at the local origin."""

    radius: float = 1.0


@dataclass
class Plane(Object):
    """The plane z = 0 with normal +z; as a solid, the half-space z <= 0."""


@dataclass
class Cylinder(Object):
    """A capped cylinder about the z axis, z in [-height/2, height/2]."""

    radius: float = 1.0
    height: float = 1.0


@dataclass(eq=False)  # compared by identity: its arrays have no single truth value
class Mesh(Object):
    """A triangle mesh read from a PLY or OBJ file (``rtref.scene.meshes``).

    Geometry is in the file's own coordinates; the mesh is placed by
    ``p_parent = R (scale * p_file) + position`` (``scale`` uniform, applied before the
    rotation), so world normals are ``R n`` and world UVs are the file's.

    Fields (the device scene and the converter read exactly these):

    ``file: Path``
        The file read (resolved against the scene's folder).
    ``scale: float``
        > 0, default 1.
    ``smooth: bool``
        True: shade with the file's vertex normals where it has them (default); False:
        flat. ``normals`` is None unless ``smooth`` and the file has normals.
    ``vertices: np.ndarray``
        (V, 3) float64, the file's positions.
    ``faces: np.ndarray``
        (F, 3) int64 indices into ``vertices``, F >= 1, each triangle counter-clockwise
        seen from its front (as in the file: nothing reordered, merged or flipped).
        Polygons are split into fans ``(v0, v1, v2), (v0, v2, v3), ...``.
    ``normals: np.ndarray | None``
        (V, 3) float64, the file's vertex normals (finite, non-zero, not necessarily unit
        length), or None: flat shading with the geometric normal.
    ``uvs: np.ndarray | None``
        (V, 2) float64, the file's (u, v) per vertex, or None (then a texture or bump
        map on the mesh is an error).

    An OBJ position used with several UVs or normals is one vertex per distinct use, so
    every vertex has one UV and one normal. A mesh is a surface, not a solid: it may not
    be an operand of a CSG node. Build one from arrays with
    :func:`rtref.scene.meshes.mesh_from_arrays`, which checks them as a file's would be.
    """

    file: Path = field(default_factory=lambda: Path("<arrays>"))
    scale: float = 1.0
    smooth: bool = True
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)), repr=False)
    faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64),
                              repr=False)
    normals: np.ndarray | None = field(default=None, repr=False)
    uvs: np.ndarray | None = field(default=None, repr=False)

    @property
    def triangle_count(self) -> int:
        return int(len(self.faces))


@dataclass
class CSG(Object):
    """``op`` in {"union", "intersection", "difference"} of the objects named ``left``,
    ``right``. ``left_obj`` / ``right_obj`` are filled in once names are resolved."""

    op: str = "union"
    left: str = ""
    right: str = ""
    left_obj: Object | None = None
    right_obj: Object | None = None


LIGHT_KINDS = ("point", "spot", "directional")


@dataclass
class Light:
    """A delta light, one of ``LIGHT_KINDS`` (Mitsuba 3's ``point``, ``spot`` and
    ``directional`` emitters):

    - ``point``: radiant intensity ``intensity * color`` [W/sr per channel] in every
      direction from ``position``;
    - ``spot``: the same from ``position`` toward ``direction`` (the beam's axis), times
      Mitsuba's falloff ``s(theta)``: 1 within ``beam_width`` degrees of the axis, then
      falling linearly in the angle, ``(cutoff - theta) / (cutoff - beam_width)``, to 0
      at ``cutoff_angle`` degrees and beyond (:func:`rtref.device.lights.spot_falloff`);
      ``beam_width`` None is 3/4 of ``cutoff_angle``, as in Mitsuba;
    - ``directional``: an infinitely distant light, irradiance ``intensity * color``
      [W/m^2 per channel] on a surface facing it, arriving along ``direction`` (where
      the light travels; ``position`` is unused).

    ``direction`` need not be unit length; :func:`rtref.device.lights.check_light`
    says what is refused.

    A spot may project an image (Mitsuba's spot ``texture``): ``texture`` multiplies its
    intensity by the image's colour at ``uv = 1/2 + (x, y) / (2 z tan(cutoff_angle))``
    (lookup coordinates of :class:`ImageMap`'s ``(s, t) = uv * scale + offset``), where
    ``(x, y, z)`` is the emitted direction in the spot's frame: ``rotation``, the 3x3
    proper rotation whose columns are that frame's x, y and z axes in the world (z along
    ``direction``; None: no texture, any frame about the axis).
    """

    intensity: float = 1.0
    color: Vec3 = (1.0, 1.0, 1.0)
    position: Vec3 = (0.0, 0.0, 0.0)
    name: str | None = None
    location: Location = field(default_factory=Location)
    kind: str = "point"
    direction: Vec3 = (0.0, 0.0, 1.0)
    cutoff_angle: float = 20.0
    beam_width: float | None = None
    texture: ImageMap | None = None
    rotation: tuple | None = None

    @property
    def beam(self) -> float:
        """The spot's full-intensity half-angle in degrees (Mitsuba's default: 3/4 of
        the cutoff)."""
        return self.cutoff_angle * 0.75 if self.beam_width is None else self.beam_width


@dataclass
class EnvironmentMap:
    """Radiance arriving from every direction, from a latitude-longitude image (Mitsuba 3's
    ``envmap``, :mod:`rtref.device.environment`).

    ``pixels``: linear RGB radiance, float32, shape (H, W, 3), H >= 3 and W >= 2, every
    value finite and >= 0; row 0 is the map's zenith (its local +y), row ``j`` lies at
    ``theta = pi j / (H - 1)``, column ``i`` is centred at ``phi = 2 pi (i + 1/2) / W``
    with ``phi = atan2(x, -z)``. ``scale`` multiplies the texels. ``rotation``: the 3x3
    orthogonal matrix taking the map's frame to the world (``to_world``). ``file``: where
    the texels were read (None: given in Python).
    """

    pixels: np.ndarray
    scale: float = 1.0
    rotation: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    file: Path | None = None
    location: Location = field(default_factory=Location)


@dataclass
class Background:
    """The environment: radiance ``color`` from every direction, or an ``envmap`` (then
    ``color`` must be black); ``ior`` fills the space between objects."""

    color: Vec3 = (0.0, 0.0, 0.0)
    ior: float = 1.0
    location: Location = field(default_factory=Location)
    envmap: EnvironmentMap | None = None

    @property
    def emits(self) -> bool:
        """Whether any light arrives from the environment."""
        m = self.envmap
        return max(self.color) > 0 or (m is not None and m.scale > 0
                                       and float(np.max(m.pixels)) > 0)


@dataclass
class FilmCrop:
    """A window of a larger film (Mitsuba's ``hdrfilm`` crop): the image shows pixels
    ``[x, x + width) x [y, y + height)`` (from the top-left) of a ``full_width x
    full_height`` film, the one the camera's ``fov`` spans. Rendered at the crop's own
    size, pixel ``(i, j)`` is the full film's ``(i + x, j + y)``. At another
    resolution ``w x h`` (options override the size) the window keeps its horizontal
    extent, is sampled ``w`` pixels wide, and its vertical extent is ``h`` pixels of
    that pitch about the window's centre: the way a whole film keeps its horizontal
    field of view at another size. Not in the scene format (the Mitsuba reader makes it).
    """

    full_width: int
    full_height: int
    x: int
    y: int
    width: int
    height: int


@dataclass
class Camera:
    """A pinhole looking along its local +x, +z up, ``fov`` horizontal degrees;
    ``crop``: the image is a window of a larger film (None: the whole film).

    ``fov_axis`` (a Mitsuba file's; the scene format's is ``"x"``): the axis whose angle
    ``axis_fov`` the file fixes, one of Mitsuba's ``x``, ``y``, ``diagonal``,
    ``smaller``, ``larger``; an image of another shape than the file's film keeps that
    angle, as Mitsuba's ``parse_fov`` does (:meth:`horizontal_fov`)."""

    fov: float = 45.0
    transform: Transform = field(default_factory=Transform)
    location: Location = field(default_factory=Location)
    crop: FilmCrop | None = None
    fov_axis: str = "x"
    axis_fov: float | None = None

    def horizontal_fov(self, width: int, height: int) -> float:
        """The horizontal field of view of a ``width x height`` image (degrees)."""
        if self.axis_fov is None or self.crop is not None:
            return self.fov  # a crop is a window of the file's own film
        return horizontal_fov(self.axis_fov, self.fov_axis, width / height)


@dataclass
class RenderSettings:
    """The optional ``<render>`` element: defaults that the command line overrides.

    None means "not given": the renderer applies its own default.
    """

    width: int | None = None
    height: int | None = None
    spp: int | None = None
    integrator: str | None = None
    max_depth: int | None = None
    aa: str | None = None
    plots: int | None = None
    rays: int | None = None
    photons: int | None = None
    k: int | None = None
    radius: float | None = None
    seed: int | None = None
    location: Location = field(default_factory=Location)


@dataclass
class Scene:
    """A whole scene description.

    ``objects`` lists every object in file order (CSG children included); ``roots`` are
    the ones rendered on their own (not referenced by any CSG node).
    """

    objects: list[Object] = field(default_factory=list)
    lights: list[Light] = field(default_factory=list)
    background: Background = field(default_factory=Background)
    camera: Camera = field(default_factory=Camera)
    render: RenderSettings = field(default_factory=RenderSettings)
    source: Path | None = None
    base_dir: Path | None = None
    # The differentiable parameters rtref.traverse made for this scene (an
    # rtref.ad.params.SceneParameters): rtref.render passes them to the renderer.
    parameters: object | None = field(default=None, repr=False, compare=False)

    @property
    def roots(self) -> list[Object]:
        referenced = {id(o) for c in self.objects if isinstance(c, CSG)
                      for o in (c.left_obj, c.right_obj) if o is not None}
        return [o for o in self.objects if id(o) not in referenced]

    @property
    def name(self) -> str:
        return self.source.stem if self.source is not None else "scene"
