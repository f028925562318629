"""``rtref.render``: options, integrator choice and the film, behind one call."""

from __future__ import annotations

from dataclasses import dataclass

from rtref.device import scene as device_mod
from rtref.device.effects import Effects
from rtref.integrators import registry
from rtref.integrators.registry import NAMES
from rtref.rendering.film import FilmResult
from rtref.rendering.options import Options, resolve_options
from rtref.scene.description import Scene
from rtref.scene.errors import SceneError


def choose_integrator(name: str, effects: Effects, paths: str | None = None) -> str:
    """The integrator ``auto`` stands for (see :func:`choose_integrator_why`)."""
    return choose_integrator_why(name, effects, paths)[0]


def choose_integrator_why(name: str, effects: Effects,
                          paths: str | None = None) -> tuple[str, str]:
    """The integrator and why. ``auto`` decides from the scene's light path classes
    (:func:`rtref.lpe.classes.choose`): photon mapping where point lights reach smooth
    surfaces through specular ones (caustics), Whitted's ray tracer where point lights
    on opaque surfaces are all there is, else the path tracer; with an expression, the
    first of whitted, path, photon that computes all of its paths."""
    from rtref.lpe import compile_lpe
    from rtref.lpe.classes import choose

    lpe = compile_lpe(paths) if paths is not None else None
    if name == "auto":
        return choose(effects, lpe)
    if name not in NAMES:
        raise SceneError(f"integrator {name!r} is not implemented in this version of rtref; "
                         f"available: {', '.join(NAMES)} (or auto)")
    return name, "asked for"


@dataclass
class RenderResult:
    film: FilmResult
    integrator: str
    effects: Effects
    options: Options
    reason: str = ""  # why this integrator (auto's choice)


def render_result(scene: Scene, progress=None, params=None, options: Options | None = None,
                  **given) -> RenderResult:
    """Render and return the image with its variance, timing and what was chosen.
    ``options``: options resolved for this scene, or ``given``: option values
    (:func:`rtref.rendering.options.resolve_options`). ``params``: the scene's
    differentiable parameters (:func:`rtref.traverse`), whose values the render uses;
    with a gradient enabled on one, the image is differentiable (:mod:`rtref.ad.render_op`)."""
    opts = resolve_options(scene, options, **given)
    dev = device_mod.build(scene, opts.width, opts.height, params)
    name, reason = choose_integrator_why(opts.integrator, dev.effects, opts.paths)
    pf = None
    if opts.paths is not None:
        from rtref.lpe import compile_lpe
        from rtref.lpe.classes import check_integrator
        from rtref.lpe.filter import PathFilter

        lpe = compile_lpe(opts.paths)
        check_integrator(lpe, name, dev.effects)
        pf = PathFilter(lpe, dev.effects, opts.prune)
    integrator = registry.get(name)(opts, pf)
    if params is not None and params.grad_enabled():
        from rtref.ad import render_op

        film, image = render_op.render(scene, params, integrator,
                                       lambda: device_mod.build(scene, opts.width, opts.height))
        film.image = image
    else:
        film = integrator.render(dev, progress)
    return RenderResult(film, name, dev.effects, opts, reason)
