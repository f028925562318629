"""``rtref.render``: options, integrator choice and the film, behind one call."""

from __future__ import annotations

from dataclasses import dataclass

from rtref.device import scene as device_mod
from rtref.device.effects import Effects
from rtref.integrators import path, whitted
from rtref.integrators.registry import NAMES
from rtref.rendering.film import FilmResult, render_film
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


def render_result(scene: Scene, progress=None, **options) -> RenderResult:
    """Render and return the image with its variance, timing and what was chosen."""
    opts = resolve_options(scene, **options)
    params = getattr(scene, "_rtref_params", None)  # set by rtref.traverse
    dev = device_mod.build(scene, opts.width, opts.height, params)
    integrator, reason = choose_integrator_why(opts.integrator, dev.effects, opts.paths)
    max_depth = opts.max_depth
    pf = None
    if opts.paths is not None:
        from rtref.lpe import compile_lpe
        from rtref.lpe.classes import check_integrator
        from rtref.lpe.filter import PathFilter

        lpe = compile_lpe(opts.paths)
        check_integrator(lpe, integrator, dev.effects)
        pf = PathFilter(lpe, dev.effects, opts.prune)

    if integrator == "whitted":
        def radiance(scene_dev, ray, rng, active):
            return whitted.radiance(scene_dev, ray, max_depth, active, pf)
    elif integrator == "photon":
        from rtref.integrators import photon_mapping as photon

        settings = photon.PhotonSettings(opts.photons, opts.k, opts.radius,
                                         opts.final_gather, max_depth,
                                         opts.photon_filter == "cone", opts.caustic_photons)
        maps = photon.PhotonMaps(dev, settings, opts.seed, pf)

        def radiance(scene_dev, ray, rng, active):
            return photon.radiance(scene_dev, maps, settings, ray, rng, active, pf)
    else:
        subset = opts.subset

        def radiance(scene_dev, ray, rng, active):
            return path.radiance(scene_dev, ray, rng, max_depth, active, subset, pf)

    spp = opts.spp
    if integrator == "whitted":
        # Deterministic: a camera ray traced twice returns the same radiance, so fixed
        # ray positions are traced once each (the pixel centre, or the g x g grid).
        if opts.aa == "none":
            spp = 1
        elif opts.aa == "super":
            spp = min(spp, opts.plots**2)
    if params is not None and params.grad_enabled():
        from rtref.ad import render_op as diff

        film, image = diff.render(scene, params, opts, integrator, spp,
                                  lambda: device_mod.build(scene, opts.width, opts.height))
        film.image = image
        return RenderResult(film, integrator, dev.effects, opts, reason)
    if integrator == "sppm":
        from rtref.integrators.sppm import render_sppm

        return RenderResult(render_sppm(dev, opts, progress, pf), integrator, dev.effects,
                            opts, reason)
    if opts.aa == "adaptive":
        from rtref.rendering.adaptive import render_adaptive

        film = render_adaptive(dev, radiance, opts, progress,
                               deterministic=integrator == "whitted")
    else:
        film = render_film(dev, radiance, spp, opts.aa, opts.plots, opts.rays, opts.seed,
                           progress)
    return RenderResult(film, integrator, dev.effects, opts, reason)
