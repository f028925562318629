"""Running one job in this process: rtref's integrators and Mitsuba 3's, timed alike.

Both renderers run on Dr.Jit, so both are timed the same way
(:func:`rtref.rendering.driver.timed`): wall time once the kernels finished, with the
kernel compilation that Dr.Jit's kernel history reports taken out (``compile_seconds``)
and the rest reported as ``seconds``. A Mitsuba job renders the scene as converted for
Mitsuba (:func:`rtref.convert.convert`, with rtref's exact BSDF plugins) with the named
integrator, at the same size, samples and ``max_depth``.

A wall-time budget (``Job.seconds``) becomes a sample count: probe renders at 1, 2, 4,
... spp (seeds of their own; each twice, the shorter counts), until one takes a
sixteenth of the budget and twice the first probe's time (a photon map's or a kernel
launch's fixed cost dominates the first ones), or an eighth of the budget (the probes
cost at most about half of it, not counted in the job's time); the last two give the
fixed cost ``a`` and the cost per sample ``b`` of the execution, and the job renders
``max(1, round((T - a) / b))`` samples, recording the time it actually took: equal time
is approximate, and the plots use the times taken. One render of a planned size, rather
than chunks until the clock runs out, keeps every estimator what it is at a sample count
(SPPM's passes are one chain, not several).
"""

from __future__ import annotations

import functools
import warnings

import numpy as np

from rtref.core.machine import this_machine
from rtref.study.jobs import Job, JobResult

__all__ = ["execute", "mitsuba_tree", "planned_spp"]

PROBE_MAX = 2**20  # the largest probe, spp
PROBE_SEED = 900_001  # probes draw seeds no job uses


@functools.cache
def load_scene(path: str, source: str | None = None, allow_outside_paths: bool = False):
    """The scene of a job: its file, or ``source`` (XML text) for a scene without one."""
    import rtref

    if source is not None:
        return rtref.loads(source)
    return rtref.load(path, allow_outside_paths=allow_outside_paths)


def execute(job: Job) -> JobResult:
    """Render ``job``; the result's ``spp`` is what the renderer traced (a deterministic
    integrator traces each fixed ray position once). A job that fails on its own input
    (a :class:`rtref.SceneError`) returns a result with ``error`` set rather than
    raising, so that it is reported once and not retried."""
    from rtref.scene.errors import SceneError

    try:
        scene = load_scene(job.scene, job.source,
                           bool(dict(job.options).get("allow_outside_paths", False)))
        render = _mitsuba if job.renderer == "mitsuba" else _rtref
        spp = job.spp if job.spp is not None else planned_spp(
            lambda n, seed: render(scene, job, n, seed)[3], job.seconds, job.seed)
        mean, var, dof, timing, rendered = render(scene, job, spp, job.seed)
    except SceneError as e:
        return JobResult(np.zeros((0, 0, 3)), None, 0, 0.0, 0.0, machine=this_machine(),
                         error=str(e))
    return JobResult(mean, var, rendered, timing.execute, timing.compile, dof, this_machine())


def planned_spp(run, seconds: float, seed: int) -> int:
    """The sample count whose execution takes about ``seconds``: ``run(spp, seed)`` renders
    and returns its Timing (module docstring)."""
    points, n = [], 1
    while True:
        # The shorter of two: other work on the machine only ever adds time.
        t = min(run(n, PROBE_SEED + 128 * seed + 2 * len(points) + i).execute
                for i in range(2))
        points.append((n, t))
        # Stop once the probe is a sixteenth of the budget and its samples cost as much
        # as the fixed part (before that, their difference is mostly noise), or once
        # it took an eighth of the budget, which is then mostly fixed cost.
        if len(points) > 1 and ((t >= 2 * points[0][1] and t >= seconds / 16)
                                or t >= seconds / 8 or n >= PROBE_MAX):
            break
        n *= 2
    n2, t2 = points[-1]
    b = t2 / n2  # no fixed cost, where one probe is all there is or the two disagree
    if len(points) > 1:
        n1, t1 = points[-2]
        if t2 > t1:
            b = (t2 - t1) / (n2 - n1)
    a = max(t2 - b * n2, 0.0)
    return max(1, int(round((seconds - a) / max(b, 1e-12))))


def _rtref(scene, job: Job, spp: int, seed: int):
    from rtref.rendering.render import render_result

    opts = dict(job.options)
    opts.pop("allow_outside_paths", None)  # how the scene was loaded
    r = render_result(scene, integrator=job.integrator, spp=spp, seed=seed, **opts)
    film = r.film
    mean = np.asarray(film.image, dtype=np.float32)
    var = np.asarray(film.variance, dtype=np.float32)
    # SPPM's film reports no variance of its own (it is not an average of samples).
    if not np.any(var) and job.integrator == "sppm":
        var = None
    # A deterministic integrator traces each fixed ray position once (film.spp).
    return (mean, var, (film.variance_dof if var is not None else None), film.timing,
            int(film.spp))


# Mitsuba integrators that take max_depth and rr_depth (the others get their type alone).
_DEPTH_PLUGINS = ("path", "ptracer", "volpath", "volpathmis", "prb", "prb_basic", "prbvolpath")


def mitsuba_tree(scene, integrator: str, options: dict, spp: int) -> dict:
    """The converted scene dict with Mitsuba's ``integrator`` (a plugin name), the
    converter's own settings kept (``max_depth``, ``rr_depth``, emitters visible)."""
    from rtref.convert import convert

    md = int(options.get("max_depth", 8))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = convert(scene, integrator="path", aa="stochastic",
                    width=int(options["width"]), height=int(options["height"]), spp=spp,
                    max_depth=md, plugins=True)
    tree = c.to_dict()
    base = tree["integrator"]
    tree["integrator"] = ({**base, "type": integrator} if integrator in _DEPTH_PLUGINS
                          else {"type": integrator})
    return tree


def _mitsuba(scene, job: Job, spp: int, seed: int):
    import mitsuba as mi

    from rtref.rendering.driver import Timing, timed

    if mi.variant() is None:
        mi.set_variant("llvm_ad_rgb")
    opts = dict(job.options)
    name = job.integrator.split(":", 1)[1]
    integrator = None
    if "light_spheres" in opts:  # point lights as small emitting spheres (caustic_refs)
        # The lights are replaced in the converted tree, a Mitsuba file's too: as
        # written, the file has no spheres.
        tree = mitsuba_tree(scene, name, opts, spp)
        ms, integrator = _sphere_scene(tree, float(opts["light_spheres"]))
    elif job.source is None and _is_mitsuba_file(job.scene):
        # A Mitsuba file renders as written, at the job's size and depth.
        from rtref.scene.mitsuba_reader import mitsuba_scene

        ms, integrator = mitsuba_scene(job.scene, name, int(opts["width"]),
                                       int(opts["height"]), int(opts.get("max_depth", 8)),
                                       name in _DEPTH_PLUGINS)
    else:
        ms = mi.load_dict(mitsuba_tree(scene, name, opts, spp))
    timing = Timing()
    used = integrator if integrator is not None else ms.integrator()
    try:
        with timed(timing):
            image = np.asarray(mi.render(ms, integrator=integrator, spp=spp, seed=seed),
                               dtype=np.float32)
    except RuntimeError:
        if used.should_stop():  # Ctrl-C: Mitsuba's handler cancelled the render
            raise KeyboardInterrupt from None
        raise
    if used.should_stop():
        # Mitsuba's own Ctrl-C handler cancels a render, which may then return the part
        # it had: never a finished job.
        raise KeyboardInterrupt
    return image, None, None, timing, spp


def _is_mitsuba_file(path: str) -> bool:
    from rtref.scene.mitsuba_reader import is_mitsuba

    try:
        with open(path, "rb") as f:
            return is_mitsuba(f.read(1 << 16))
    except OSError:
        return False


def _tensors_copied(tree):
    """``tree`` with a new handle on each tensor: ``mitsuba.load_dict`` moves a tensor
    (a bitmap's data) out of the object it is given, so a dict loaded twice needs
    one per load."""
    import drjit as dr

    if isinstance(tree, dict):
        return {k: _tensors_copied(v) for k, v in tree.items()}
    return type(tree)(tree) if dr.is_tensor_v(tree) else tree


def _sphere_scene(tree: dict, fraction: float):
    """The scene with each point light a sphere of ``fraction`` times its clearance and
    the integrator that hides the spheres from the camera (:mod:`rtref.validation.
    sphere_path`)."""
    import mitsuba as mi

    from rtref.validation.caustic_refs import light_clearance
    from rtref.validation.sphere_path import SpherePath, sphere_emitters, substitute_point_lights

    base = mi.load_dict(_tensors_copied(tree))
    lights = [v for v in tree.values() if isinstance(v, dict) and v.get("type") == "point"]
    radii = [fraction * light_clearance(base, v["position"]) for v in lights]
    sub, keys = substitute_point_lights(tree, radii)
    ms = mi.load_dict(sub)
    props = mi.Properties()
    props["max_depth"] = int(tree["integrator"]["max_depth"])
    props["rr_depth"] = int(tree["integrator"]["rr_depth"])
    integ = SpherePath(props)
    integ.hidden = sphere_emitters(ms, keys)
    return ms, integ
