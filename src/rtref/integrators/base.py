"""The integrator contract, in the spirit of Mitsuba 3's ``SamplingIntegrator``.

An integrator is a class with a name (its entry in :mod:`rtref.integrators.registry`),
which declares what it is (differentiable, deterministic, which light paths it
estimates) and implements

- ``prepare(scene)``: work done once per render before the camera samples (photon
  maps); nothing by default;
- ``sample(scene, ray, sampler, active)``: the radiance along camera rays ``ray``,
  drawing random numbers from ``sampler`` (a PCG32 per lane) after the camera sample's
  own two, traced in one Dr.Jit kernel per pass;
- ``render(scene, progress)``: the whole image. By default the camera samples of
  :mod:`rtref.rendering.driver` through :meth:`sample` (the film, or adaptive
  antialiasing); a progressive integrator such as SPPM overrides it.

A differentiable integrator also implements ``sample_adjoint(scene, ray, sampler,
active, dL)`` (reverse mode: back-propagate ``dL``, the adjoint radiance of each camera
sample, from inside the kernel) or, with ``adjoint_by_loop_ad``, lets Dr.Jit's loop AD
differentiate :meth:`sample` one camera sample at a time (:mod:`rtref.ad.render_op`).
"""

from __future__ import annotations

from typing import ClassVar

from rtref.rendering.adaptive import render_adaptive
from rtref.rendering.driver import CameraSamples, Timing, timed
from rtref.rendering.film import FilmResult, render_film


class Integrator:
    """Base of every integrator (see the module docstring)."""

    name: ClassVar[str]
    differentiable: ClassVar[bool] = False
    # A camera ray traced twice returns the same radiance: fixed ray positions are traced
    # once each, and adaptive antialiasing needs one round.
    deterministic: ClassVar[bool] = False
    # The expectation of a render is the image (else the estimator is consistent: its
    # bias falls as the photon count grows, and the validation suite measures it).
    unbiased: ClassVar[bool] = True
    # Reverse mode through Dr.Jit's loop AD, one camera sample at a time (else
    # sample_adjoint).
    adjoint_by_loop_ad: ClassVar[bool] = False
    # Why it misses light paths it does not estimate (rtref.lpe.classes), for messages.
    misses: ClassVar[str] = "the integrator does not estimate these paths"
    # Why ``auto`` picks it for a light path expression it computes whole; None: auto
    # never picks it for one (the candidates are tried in the registry's order).
    auto_reason: ClassVar[str | None] = None

    def __init__(self, options, paths=None):
        """``options``: resolved render options (rtref.rendering.options.Options);
        ``paths``: a light path filter (rtref.lpe.filter.PathFilter) or None."""
        self.options = options
        self.paths = paths

    @staticmethod
    def estimates(effects) -> list[str]:
        """The light paths this integrator estimates in a scene of ``effects``, as light
        path expressions over the scene's vertex types (``types``: see
        :func:`rtref.lpe.classes.vertex_types`), whose union is what it computes."""
        raise NotImplementedError

    @property
    def spp(self) -> int:
        """Camera samples per pixel. A deterministic integrator traces each fixed ray
        position once: the pixel centre (``aa none``), the cells of a regular grid
        (``super``)."""
        o = self.options
        if self.deterministic:
            if o.aa == "none":
                return 1
            if o.aa == "super":
                return min(o.spp, o.plots**2)
        return o.spp

    def prepare(self, scene) -> None:
        """Work done once per render, before the camera samples."""

    def sample(self, scene, ray, sampler, active):
        raise NotImplementedError

    def sample_adjoint(self, scene, ray, sampler, active, dL) -> None:
        raise NotImplementedError(f"{self.name} has no adjoint sample")

    def render(self, scene, progress=None) -> FilmResult:
        """The image: the camera samples through :meth:`sample` (or adaptive
        antialiasing's rays). Its timing includes :meth:`prepare`: a photon map is part
        of what a render costs, and equal-time comparisons charge it."""
        before = Timing()
        with timed(before):
            self.prepare(scene)
        if self.options.aa == "adaptive":
            film = render_adaptive(scene, self.sample, self.options, progress,
                                   deterministic=self.deterministic)
        else:
            film = render_film(scene, self.sample,
                               CameraSamples.of(scene, self.options, self.spp), progress)
        film.timing.add(before)
        return film
