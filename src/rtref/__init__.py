"""rtref: a reference renderer in Dr.Jit, validated against Mitsuba 3.

The public API of ``shared/spec/interfaces.md``::

    scene = rtref.load("scenes/default.xml")
    img = rtref.render(scene, integrator="whitted", spp=16)  # TensorXf (H, W, 3)
    rtref.write("out.exr", img)

Importing ``rtref`` does not import Dr.Jit (the first render does), but it sets
``DRJIT_LIBLLVM_PATH`` to a libLLVM that works (:mod:`rtref.core.llvm`), so import rtref
before drjit or mitsuba.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from rtref.core import llvm as _llvm
from rtref.scene import SceneError, SceneWarning
from rtref.scene import load as _load_rtref
from rtref.scene import loads as _loads_rtref

# Choose a working libLLVM now, cheaply, so that importing drjit or mitsuba after rtref
# is safe too.
_llvm.configure()

__version__ = "0.1.0"

if TYPE_CHECKING:  # pragma: no cover
    from rtref.core.backend import TensorXf
    from rtref.scene.description import Scene


def load(path: str | os.PathLike[str], *, allow_outside_paths: bool = False) -> Scene:
    """Read the scene file at ``path``: rtref's format (:func:`rtref.scene.load`), or a
    Mitsuba 3 scene (``<scene version="3...">``, :mod:`rtref.scene.mitsuba_reader`).

    ``allow_outside_paths`` accepts file paths that are absolute or leave the scene's
    folder (refused by default). Raises :class:`SceneError` for bad input.
    """
    from pathlib import Path

    from rtref.scene import mitsuba_reader

    try:
        with open(path, "rb") as f:
            head = f.read(1 << 16)
    except OSError:
        head = b""  # the rtref reader reports the unreadable file
    if mitsuba_reader.is_mitsuba(head):
        return mitsuba_reader.load(Path(path), allow_outside_paths=allow_outside_paths)
    return _load_rtref(path, allow_outside_paths=allow_outside_paths)


def loads(text: str | bytes, base_dir: str | os.PathLike[str] | None = None, *,
          source_name: str = "<string>", allow_outside_paths: bool = False) -> Scene:
    """A scene from XML text, either format (as :func:`load`); file paths resolve
    against ``base_dir`` (default: the current directory)."""
    from rtref.scene import mitsuba_reader

    read = mitsuba_reader.loads if mitsuba_reader.is_mitsuba(text) else _loads_rtref
    return read(text, base_dir, source_name=source_name,
                allow_outside_paths=allow_outside_paths)


def render(scene: Scene, precision: str | None = None, **options: Any) -> TensorXf:
    """Render ``scene``; returns linear radiance as a Dr.Jit ``TensorXf`` (H, W, 3).

    Options (all optional; each overrides the scene's ``<render>``, which overrides the default):

    - ``integrator``, one of 'auto', 'whitted', 'path', 'photon', 'sppm': integrator; auto
      chooses from what the scene contains and says which (default auto).
    - ``spp``: samples (camera rays) per pixel (default 16).
    - ``width``: image width in pixels (default 256).
    - ``height``: image height in pixels (default 192).
    - ``aa``, one of 'none', 'super', 'stochastic', 'adaptive': antialiasing: pixel centres,
      a regular or a jittered grid of cells, or corner rays subdivided where they differ
      (default stochastic).
    - ``plots``: antialiasing cells per pixel side (default from spp and rays: the largest G
      with G^2 x rays <= spp).
    - ``rays``: rays per antialiasing cell (default 1).
    - ``aa_threshold``: adaptive: corner difference that triggers subdivision (default
      0.05).
    - ``aa_depth``: adaptive: subdivision levels (default 2).
    - ``max_depth``: longest path in segments, as Mitsuba's max_depth (default 8).
    - ``photons``: photon, sppm: photons emitted, per pass for sppm (default 100000).
    - ``k``: photon: photons per radiance estimate (default 50).
    - ``radius``: photon: maximum search distance of an estimate (default 0.1).
    - ``caustic_photons``: photon: shoot N photons apart for the caustic map; 0 shares one
      map (default 0).
    - ``photon_filter``, one of 'box', 'cone': photon: weight of the photons in an estimate
      (default box).
    - ``final_gather``: photon: final gathering rays at the first diffuse vertex; 0 turns it
      off (default 0).
    - ``paths``: only light paths matching EXPR (default every light path).
    - ``subset``, None or 'whitted': path: only the light paths Whitted's integrator follows
      (default every light path).
    - ``seed``: random seed (default 0).

    The list follows the declarations in :mod:`rtref.rendering.options`; ``paths`` takes
    a light path expression (:mod:`rtref.lpe`).

    ``precision`` (``"single"`` or ``"double"``; default: ``RTREF_PRECISION``, else
    single) picks 32- or 64-bit floats for the whole computation; a process that already
    rendered in the other one renders in a child process (:mod:`rtref.core.precision`).
    Raises :class:`SceneError` for bad options or what cannot be rendered.
    """
    from rtref.core import precision as precision_mod

    if not precision_mod.select(precision):
        return precision_mod.render_in_child(scene, precision, options)
    from rtref.rendering.render import render_result

    return render_result(scene, params=scene.parameters, **options).film.image


def write(path, image, exposure: float = 0.0) -> None:
    """Write ``image`` (anything ``numpy.asarray`` takes, (H, W, 3)) atomically.

    ``.exr``: linear float32 R, G, B; ``.png``: 8-bit sRGB after ``exposure`` stops.
    """
    from rtref.io.images import write_image

    write_image(path, image, exposure=exposure)


def traverse(scene: Scene):
    """The differentiable parameters of ``scene`` by name (:mod:`rtref.ad.params`):
    ``params[key]``, ``dr.enable_grad(params[key])``, ``params.update()``; renders of
    ``scene`` use them from then on."""
    from rtref.ad.params import traverse as _traverse

    return _traverse(scene)


def to_mitsuba(scene: Scene, **options: Any) -> dict:
    """The scene as a Mitsuba 3 scene dict for ``mitsuba.load_dict`` (the converter,
    :mod:`rtref.convert`); approximations are issued as ``ConversionWarning``."""
    from rtref.convert import to_mitsuba as convert

    return convert(scene, **options)


__all__ = ["SceneError", "SceneWarning", "__version__", "load", "loads", "render",
           "to_mitsuba", "traverse", "write"]
