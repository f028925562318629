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

from typing import TYPE_CHECKING, Any

from rtref.core import llvm as _llvm
from rtref.scene import SceneError, SceneWarning, load, loads

# Choose a working libLLVM now, cheaply, so that importing drjit or mitsuba after rtref
# is safe too.
_llvm.configure()

__version__ = "0.1.0"

if TYPE_CHECKING:  # pragma: no cover
    from rtref.core.backend import TensorXf
    from rtref.scene.description import Scene


def render(scene: Scene, precision: str | None = None, **options: Any) -> TensorXf:
    """Render ``scene``; returns linear radiance as a Dr.Jit ``TensorXf`` (H, W, 3).

    Options (all optional, overriding the scene's ``<render>``): ``integrator``,
    ``spp``, ``width``, ``height``, ``aa``, ``plots``, ``rays``, ``max_depth``,
    ``photons``, ``k``, ``radius``, ``seed``, ``aa_threshold``, ``aa_depth``,
    ``paths`` (a light path expression, :mod:`rtref.lpe`).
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
