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
from rtref.core.backend import Array2f, Bool, Color3f, TensorXf, UInt32, dr
from rtref.device.camera import pixel_coords, sample_offsets
from rtref.integrators import prb, whitted
from rtref.rendering.film import render_film
from rtref.scene.errors import SceneError

DIFFERENTIABLE = ("whitted", "path")


def check(integrator: str, opts, params) -> None:
    """Refuse what the differentiable render cannot do, with why."""
    if integrator not in DIFFERENTIABLE:
        raise SceneError(f"integrator {integrator!r} is not differentiable (gradients are "
                         f"enabled on scene parameters); use one of "
                         f"{', '.join(DIFFERENTIABLE)}")
    if opts.paths is not None:
        raise SceneError("paths (a light path expression) is not differentiable; render "
                         "the gradient of the whole image")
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

    def __init__(self, scene, params, opts, integrator: str, spp: int, build):
        self.scene, self.params, self.opts = scene, params, opts
        self.integrator, self.spp, self.build = integrator, spp, build
        self.primal = None  # the primal FilmResult (image detached, variance, timing)

    def render(self, values, mode, adjoint: TensorXf | None = None):
        o = self.opts
        dev = self.build()
        self.params.apply(dev, values)
        if self.integrator == "whitted":
            return self._whitted(dev, mode, adjoint, values)
        dL = None
        if mode == "backward":
            dL = Color3f(*(dr.ravel(adjoint)[c::3] for c in range(3))) / self.spp

        def radiance(scene_dev, ray, rng, active):
            if mode is None:
                from rtref.integrators import path

                return path.radiance(scene_dev, ray, rng, o.max_depth, active)
            return prb.replay(scene_dev, ray, rng, o.max_depth, active, dL)

        if mode == "forward":
            return _tangent_film(dev, radiance, self.spp, o)
        film = render_film(dev, radiance, self.spp, o.aa, o.plots, o.rays, o.seed)
        if mode == "backward":
            dr.eval([dr.grad(v) for v in values])
        return film

    def _whitted(self, dev, mode, adjoint, values):
        o = self.opts

        def radiance(scene_dev, ray, rng, active):
            return whitted.radiance(scene_dev, ray, o.max_depth, active)

        if mode is None:
            return render_film(dev, radiance, self.spp, o.aa, o.plots, o.rays, o.seed)
        if mode == "forward":
            return _tangent_film(dev, radiance, self.spp, o)
        # Reverse: one camera sample at a time, the Whitted loop in evaluated mode (its
        # loop AD records each branch), with the primal's sample positions.
        dL = Color3f(*(dr.ravel(adjoint)[c::3] for c in range(3))) / self.spp
        for ray in _camera_samples(dev, self.spp, o):
            with dr.resume_grad():
                with dr.scoped_set_flag(dr.JitFlag.SymbolicLoops, False):
                    L = whitted.radiance(dev, ray, o.max_depth, Bool(True))
                # Keep the edges: the next sample back-propagates through the same
                # parameter-to-device part of the graph.
                dr.backward_from(dL * L, flags=dr.ADFlag.ClearInterior)
            dr.eval([dr.grad(v) for v in values])
        return None


def _tangent_film(dev, radiance, spp: int, o):
    """The film of an attached render with its image replaced by the image's tangent
    (forward mode: the parameters' copies carry the incoming tangents)."""
    with dr.resume_grad():
        film = render_film(dev, radiance, spp, o.aa, o.plots, o.rays, o.seed)
        dr.forward_to(film.image)
        film.image = dr.grad(film.image)
    return film


def _camera_samples(dev, spp: int, o):
    """The camera rays of :func:`rtref.rendering.film.render_film`, one sample index at a time:
    the same passes, seeds and random numbers (a sample draws two for its position)."""
    from rtref.core.rng import lane_streams
    from rtref.rendering.film import pass_seed, pass_sizes

    W, n_pix = dev.camera.width, dev.camera.width * dev.camera.height
    corner = pixel_coords(dr.arange(UInt32, n_pix), W)
    done = 0
    for index, k in enumerate(pass_sizes(spp)):
        for j in range(done, done + k):
            rng = lane_streams(n_pix, pass_seed(o.seed, index))
            if j > done:
                rng.advance(dr.opaque(dr.auto.ad.Int64, 2 * (j - done)))
            u = Array2f(rng.next_float32(), rng.next_float32())
            film = corner + sample_offsets(o.aa, dr.opaque(UInt32, j), o.plots, o.rays, u,
                                           spp)
            yield dev.camera.ray(film)
        done += k


def render(scene, params, opts, integrator: str, spp: int, build):
    """The primal film and the differentiable image (H, W, 3) of ``scene`` with
    ``params``' current values."""
    check(integrator, opts, params)
    job = Job(scene, params, opts, integrator, spp, build)
    image = dr.custom(_RenderOp, params.leaves(), job)
    return job.primal, image
