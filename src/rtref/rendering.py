"""``rtref.render``: options, integrator choice and the film, behind one call.

Options come from three places, highest first: the caller's arguments (the command
line's flags), the scene's ``<render>`` element, then rtref's defaults below.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields

from rtref import device as device_mod
from rtref.camera import AA_MODES, grid_size
from rtref.effects import Effects
from rtref.film import FilmResult, render_film
from rtref.integrators import path, whitted
from rtref.scene.description import Scene
from rtref.scene.errors import SceneError
from rtref.scene.limits import check_csg_size

INTEGRATORS = ("auto", "whitted", "path", "photon", "sppm")
IMPLEMENTED = ("whitted", "path", "photon", "sppm")


@dataclass
class Options:
    """Every render option, after defaults were applied (see the module docstring)."""

    integrator: str = "auto"
    width: int = 256
    height: int = 192
    spp: int = 16
    aa: str = "stochastic"
    plots: int | None = None  # cells per pixel side; default from spp and rays
    rays: int = 1  # rays per cell
    max_depth: int = 8
    photons: int = 100_000
    k: int = 50
    radius: float = 0.1
    seed: int = 0
    aa_threshold: float = 0.05  # adaptive: largest corner difference left alone
    aa_depth: int = 2  # adaptive: subdivision levels
    subset: str | None = None  # path: "whitted" renders only Whitted's light paths
    final_gather: int = 0  # photon: gather rays at the first smooth vertex
    photon_filter: str = "box"  # photon: "box" or "cone" (Jensen's cone filter)
    caustic_photons: int = 0  # photon: a separate caustic pass of this many photons
    paths: str | None = None  # a light path expression (rtref.lpe), e.g. "LS+DE"
    prune: bool = True  # internal: trace only what the expression can accept


def _check_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise SceneError(f"option {name}: found {value!r}, expected an integer >= {low}")
    return value


def resolve_options(scene: Scene, **given) -> Options:
    """Merge the caller's options over the scene's ``<render>`` over the defaults."""
    names = {f.name for f in fields(Options)}
    unknown = sorted(set(given) - names)
    if unknown:
        raise SceneError(f"unknown render option(s) {', '.join(unknown)}; expected one "
                         f"of {', '.join(sorted(names))}")
    opts = Options()
    for f in fields(Options):
        v = given.get(f.name)
        if v is None:
            v = getattr(scene.render, f.name, None)
        if v is not None:
            setattr(opts, f.name, v)
    for name, low in (("width", 1), ("height", 1), ("spp", 1), ("rays", 1),
                      ("max_depth", 1), ("photons", 1), ("k", 1), ("seed", 0),
                      ("aa_depth", 0), ("final_gather", 0), ("caustic_photons", 0)):
        _check_int(name, getattr(opts, name), low)
    if not (isinstance(opts.radius, (int, float)) and 0 < opts.radius < float("inf")):
        raise SceneError(f"option radius: found {opts.radius!r}, expected a finite number > 0")
    if opts.plots is not None:
        _check_int("plots", opts.plots, 1)
    else:
        opts.plots = grid_size(opts.spp, opts.rays)
    if opts.integrator not in INTEGRATORS:
        raise SceneError(f"option integrator: found {opts.integrator!r}, expected one of "
                         f"{', '.join(INTEGRATORS)}")
    if opts.photon_filter not in ("box", "cone"):
        raise SceneError(f"option photon_filter: found {opts.photon_filter!r}, expected "
                         "'box' or 'cone'")
    if opts.subset not in (None, "whitted"):
        raise SceneError(f"option subset: found {opts.subset!r}, expected None or 'whitted'")
    if opts.paths is not None:
        from rtref.lpe import compile_lpe

        compile_lpe(opts.paths)  # raises LPEError (a SceneError) with the column
    if opts.aa not in AA_MODES:
        raise SceneError(f"option aa: found {opts.aa!r}, expected one of "
                         f"{', '.join(AA_MODES)}")
    check_memory(opts)
    check_csg_size(scene)
    return opts


# Bytes a stored photon takes: position, power and direction (float32 x 3 each), flags.
PHOTON_BYTES = 40


def check_memory(opts: Options) -> None:
    """Refuse a resolution or photon count whose buffers cannot fit in this machine's
    memory, before anything is allocated."""
    try:
        have = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return
    # Per pixel: two RGB float32 sums, the mean, variance and the two output tensors.
    pixels = opts.width * opts.height * 6 * 3 * 4
    if pixels > have:
        raise SceneError(
            f"resolution {opts.width} x {opts.height}: needs about {pixels / 2**30:.1f} "
            f"GiB of image buffers, more than this machine's {have / 2**30:.1f} GiB")
    photons = opts.photons * PHOTON_BYTES
    if opts.integrator in ("photon", "sppm") and photons > have:
        raise SceneError(
            f"photons {opts.photons}: needs about {photons / 2**30:.1f} GiB, more than "
            f"this machine's {have / 2**30:.1f} GiB")


def choose_integrator(name: str, effects: Effects, paths: str | None = None) -> str:
    """The integrator ``auto`` stands for (see :func:`choose_integrator_why`)."""
    return choose_integrator_why(name, effects, paths)[0]


def choose_integrator_why(name: str, effects: Effects,
                          paths: str | None = None) -> tuple[str, str]:
    """The integrator and why. ``auto`` decides from the scene's light path classes
    (:func:`rtref.lpe_scene.choose`): photon mapping where point lights reach smooth
    surfaces through specular ones (caustics), Whitted's ray tracer where point lights
    on opaque surfaces are all there is, else the path tracer; with an expression, the
    first of whitted, path, photon that computes all of its paths."""
    from rtref.lpe import compile_lpe
    from rtref.lpe_scene import choose

    lpe = compile_lpe(paths) if paths is not None else None
    if name == "auto":
        return choose(effects, lpe)
    if name not in IMPLEMENTED:
        raise SceneError(f"integrator {name!r} is not implemented in this version of rtref; "
                         f"available: {', '.join(IMPLEMENTED)} (or auto)")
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
        from rtref.lpe_device import PathFilter
        from rtref.lpe_scene import check_integrator

        lpe = compile_lpe(opts.paths)
        check_integrator(lpe, integrator, dev.effects)
        pf = PathFilter(lpe, dev.effects, opts.prune)

    if integrator == "whitted":
        def radiance(scene_dev, ray, rng, active):
            return whitted.radiance(scene_dev, ray, max_depth, active, pf)
    elif integrator == "photon":
        from rtref.integrators import photon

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
        from rtref import diff

        film, image = diff.render(scene, params, opts, integrator, spp,
                                  lambda: device_mod.build(scene, opts.width, opts.height))
        film.image = image
        return RenderResult(film, integrator, dev.effects, opts, reason)
    if integrator == "sppm":
        from rtref.integrators.sppm import render_sppm

        return RenderResult(render_sppm(dev, opts, progress, pf), integrator, dev.effects,
                            opts, reason)
    if opts.aa == "adaptive":
        from rtref.adaptive import render_adaptive

        film = render_adaptive(dev, radiance, opts, progress,
                               deterministic=integrator == "whitted")
    else:
        film = render_film(dev, radiance, spp, opts.aa, opts.plots, opts.rays, opts.seed,
                           progress)
    return RenderResult(film, integrator, dev.effects, opts, reason)
