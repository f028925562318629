"""Differentiable rendering: ``rtref.render`` as one operation in Dr.Jit's AD graph.

When a parameter of :func:`rtref.traverse` has its gradient enabled, ``rtref.render``
returns an image connected to the parameters through a :class:`dr.CustomOp`, Mitsuba's
design (``mi.render``'s ``_RenderOp``). The primal image is the ordinary render, detached.
Derivatives are computed when the AD graph asks for them:

- forward mode (``dr.forward``): the scene is rebuilt from copies of the parameters that
  carry the incoming tangents, and the render runs again with those attached;
- reverse mode (``dr.backward``): the render runs again with the same random numbers,
  and each camera sample back-propagates ``d loss / d pixel`` (divided by the samples per
  pixel) from inside the kernel.

Both modes re-trace the primal's camera rays exactly (same passes, same seeds). The path
tracer replays its paths (:mod:`rtref.integrators.prb`), so reverse mode stores nothing
per vertex and its memory does not grow with ``max_depth``. The Whitted integrator's
branching recursion is differentiated by Dr.Jit's own loop AD, in evaluated mode: that
records the loop state of every branch traced, one camera sample per pass, so its memory
grows with the number of branches of one sample (scenes/1-transmission.xml at 256 x 192:
120 MiB against the primal's 2 MiB, Dr.Jit's allocation watermark).
"""

from __future__ import annotations

from rtref.ad.params import ParameterError
from rtref.core.backend import Bool, Color3f, TensorXf, dr
from rtref.integrators import registry
from rtref.rendering.driver import CameraSamples
from rtref.rendering.film import render_film
from rtref.scene.errors import SceneError


def check(integrator, params) -> None:
    """Refuse what the differentiable render cannot do, with why."""
    opts = integrator.options
    if not integrator.differentiable:
        names = registry.differentiable()
        raise SceneError(f"integrator {integrator.name!r} is not differentiable (gradients "
                         f"are enabled on scene parameters); use one of {', '.join(names)}")
    if opts.paths is not None:
        raise SceneError("paths (a light path expression) is not differentiable; render "
                         "the gradient of the whole image")
    if opts.subset is not None:
        raise SceneError(f"subset {opts.subset!r} is not differentiable; render the "
                         "gradient of the whole image")
    if opts.aa == "adaptive":
        raise SceneError("aa 'adaptive' is not differentiable (its sample positions depend "
                         "on the image); use 'stochastic', 'super' or 'none'")
    for key in params:
        if key.endswith(".surface.refraction") and dr.grad_enabled(params[key]):
            raise ParameterError(
                f"parameter {key!r}: the gradient with respect to an index of refraction "
                "bends every path behind the surface, a geometric derivative with "
                "visibility discontinuities that rtref does not compute; set its value "
                "without enabling its gradient")


class _RenderOp(dr.CustomOp):
    """``eval(values, job)``: the image of ``job`` (a :class:`Job`) with ``values``."""

    def eval(self, values, job):
        self.values, self.job = values, job
        with dr.suspend_grad():
            job.primal = job.render(values, mode=None)
        return job.primal.image

    def _attached(self, grads=None) -> list:
        u = [dr.detach(v) for v in self.values]
        for i, x in enumerate(u):
            dr.enable_grad(x)
            if grads is not None:
                dr.set_grad(x, grads[i])
        return u

    def forward(self):
        u = self._attached(self.grad_in("values"))
        self.set_grad_out(self.job.render(u, mode="forward").image)

    def backward(self):
        u = self._attached()
        self.job.render(u, mode="backward", adjoint=self.grad_out())
        self.set_grad_in("values", [dr.grad(x) for x in u])

    def name(self):
        return "rtref.render"


class Job:
    """One render's settings, to run primal, tangent or adjoint with given values."""

    def __init__(self, params, integrator, build):
        self.params, self.integrator, self.build = params, integrator, build
        self.primal = None  # the primal FilmResult (image detached, variance, timing)

    def render(self, values, mode, adjoint: TensorXf | None = None):
        integ = self.integrator
        dev = self.build()
        self.params.apply(dev, values)
        samples = CameraSamples.of(dev, integ.options, integ.spp)
        if mode is None:
            return render_film(dev, integ.sample, samples, freeze=False)
        if mode == "forward":
            return _tangent_film(dev, self._forward_sample(), samples)
        dL = samples.to_lanes(Color3f(*(dr.ravel(adjoint)[c::3] for c in range(3)))
                              ) / samples.spp
        if integ.adjoint_by_loop_ad:
            # One camera sample at a time, the integrator's loop in evaluated mode (its
            # loop AD records each branch), with the primal's sample positions.
            for ray in samples.one_at_a_time():
                with dr.resume_grad():
                    with dr.scoped_set_flag(dr.JitFlag.SymbolicLoops, False):
                        L = integ.sample(dev, ray, None, Bool(True))
                    # Keep the edges: the next sample back-propagates through the same
                    # parameter-to-device part of the graph.
                    dr.backward_from(dL * L, flags=dr.ADFlag.ClearInterior)
                dr.eval([dr.grad(v) for v in values])
            return None

        def adjoint_sample(scene_dev, ray, rng, active):
            return integ.sample_adjoint(scene_dev, ray, rng, active, dL)

        film = render_film(dev, adjoint_sample, samples, pure=False, freeze=False)
        dr.eval([dr.grad(v) for v in values])
        return film

    def _forward_sample(self):
        """The radiance estimator whose result carries the tangents: the adjoint sample
        without an adjoint (path replay's forward mode) where there is one, else the
        sample itself (Dr.Jit's loop AD)."""
        integ = self.integrator
        if integ.adjoint_by_loop_ad:
            return integ.sample

        def tangent_sample(scene_dev, ray, rng, active):
            return integ.sample_adjoint(scene_dev, ray, rng, active, None)

        return tangent_sample


def _tangent_film(dev, radiance, samples: CameraSamples):
    """The film of an attached render with its image replaced by the image's tangent
    (forward mode: the parameters' copies carry the incoming tangents)."""
    with dr.resume_grad():
        film = render_film(dev, radiance, samples, freeze=False)
        dr.forward_to(film.image)
        film.image = dr.grad(film.image)
    return film


def render(scene, params, integrator, build):
    """The primal film and the differentiable image (H, W, 3) of ``scene`` with
    ``params``' current values, rendered by ``integrator`` (an
    :class:`rtref.integrators.base.Integrator`)."""
    check(integrator, params)
    job = Job(params, integrator, build)
    image = dr.custom(_RenderOp, params.leaves(), job)
    return job.primal, image
