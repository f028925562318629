"""rtref's render options for one render at the suite's budget: the size, the budget's
spp and photons, stratified antialiasing, and each integrator's own options from the
closed-form references (:data:`rtref.validation.references.INTEGRATOR_OPTIONS`)."""

from __future__ import annotations

from rtref.validation import references as refs
from rtref.validation.context import Context

__all__ = ["render_options"]


def render_options(ctx: Context, integrator: str, extra: dict, width: int,
                   height: int, seed: int = 1) -> dict:
    """rtref options for one render at the suite's budget."""
    b = ctx.budget
    opts = dict(width=width, height=height, spp=b.spp, seed=seed, aa="stochastic",
                photons=b.photons)
    opts.update(extra)
    opts.update(refs.INTEGRATOR_OPTIONS[integrator])
    if integrator == "sppm":
        opts["spp"] = b.sppm_passes  # passes of `photons` photons each
    return opts
