"""What every section of the validation report shares: budgets, verdicts, renders, images.

A section is a function ``section(ctx) -> SectionResult``: it renders what it needs
(through :meth:`Context.rtref` and :meth:`Context.mitsuba`, which cache), decides its
verdicts, and returns an HTML fragment and a JSON-able summary. The sections are the
modules of :mod:`rtref.validation.sections`; the runner (:mod:`rtref.validation.run`)
lists them, so adding one is one module and one line.

Verdict statuses: ``pass`` (the check holds at its stated false-positive rate),
``fail`` (it does not: a bug or a wrong claim), ``biased`` (a consistent but biased
estimator, photon mapping or SPPM, differs from the reference by more than noise, but
its error falls with the budget as its bias model says and stays within the bound that
model gives at the report's budget: :mod:`rtref.validation.bias_model`), ``skip`` (not run,
with the reason; a rendered comparison is never ``skip``).
"""

from __future__ import annotations

import html
import io
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from rtref.integrators import registry
from rtref.validation.stats import Comparison, Estimate, compare

__all__ = ["BIASED", "Budget", "Context", "SectionResult", "Verdict"]

# Consistent, biased estimators: their verdicts may say "biased" (with the bias measured).
BIASED = tuple(n for n in registry.NAMES if not registry.get(n).unbiased)
# The energy section's bound on a biased estimator's share of the emitted power (the
# matrix and the closed forms use the multi-budget test of rtref.validation.bias_model).
BIAS_LIMIT = 0.05


@dataclass
class Budget:
    """Resolutions and sample counts of one suite (quick or full)."""

    name: str
    width: int
    height: int
    spp: int  # rtref path tracer / Whitted / photon eye rays
    photons: int
    sppm_passes: int
    ref_spp: int  # Mitsuba reference: samples per replica
    ref_replicas: int  # Mitsuba reference: independent renders
    biased_replicas: int  # photon / SPPM: independent renders (seeds) per estimate
    # Mitsuba references with point-light caustics (rtref.validation.caustic_refs):
    # independent renders per sphere radius, of ref_spp samples.
    caustic_replicas: int = 16
    alpha: float = 0.01


QUICK = Budget("quick", 32, 24, 64, 50_000, 8, 256, 16, 3, 16)
FULL = Budget("full", 64, 48, 256, 100_000, 16, 1024, 32, 4, 16)


@dataclass
class Verdict:
    """One checked claim."""

    section: str
    case: str
    integrator: str
    status: str  # pass | fail | biased | skip (module docstring)
    claim: str
    p_value: float | None = None
    alpha: float | None = None
    measured: dict = field(default_factory=dict)
    note: str = ""

    def to_dict(self) -> dict:
        d = asdict(self)
        d["measured"] = {k: _jsonable(v) for k, v in self.measured.items()}
        return d


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


def json_default(x):
    """``json.dumps``' ``default`` for a report's summary: NumPy arrays and scalars as
    lists and numbers, anything else as its text."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return str(x)


@dataclass
class SectionResult:
    """A section's HTML fragment, JSON summary and verdicts."""

    key: str
    title: str
    html: str
    summary: dict
    verdicts: list[Verdict] = field(default_factory=list)


def status_for(integrator: str, cmp: Comparison, bias: float) -> str:
    """``pass`` when the renders agree; ``biased`` for a biased estimator that differs
    by at most :data:`BIAS_LIMIT` (``bias``: relative, over the image); else ``fail``."""
    if cmp.verdict == "same":
        return "pass"
    return "biased" if integrator in BIASED and abs(bias) <= BIAS_LIMIT else "fail"


def relative_bias(test: np.ndarray, ref: np.ndarray) -> float:
    """``sum(test - ref) / sum(ref)`` over all pixels and channels."""
    s = float(np.sum(ref))
    return float(np.sum(test - ref) / s) if s != 0 else float("nan")


class Context:
    """The state a suite run shares: budget, output folder, caches and the log."""

    def __init__(self, budget: Budget, out: Path, log=None,
                 selection: dict | None = None, jobs: Path | None = None,
                 executor=None) -> None:
        self.budget = budget
        # The renders' job store (rtref.study.jobs): a scene from a file or XML text is
        # rendered as a job, stored as it finishes and found there by a later run.
        self.store = None
        if jobs is not None:
            from rtref.study.jobs import JobStore

            self.store = JobStore(jobs)
            self.store.sweep()
        self.jobs_run = 0  # rendered by this run (the others were found in the store)
        self.executor = executor  # where jobs run (rtref.study.cluster); None: here
        self._digests: dict[str, str] = {}  # scene file or text -> its digest
        self.selection = selection or {}  # section key -> the cases it runs (tests)
        self.out = Path(out)
        (self.out / "img").mkdir(parents=True, exist_ok=True)
        self.cache: dict = {}
        self._log = log if log is not None else sys.stderr
        self.start = time.perf_counter()
        self.timings: dict[str, float] = {}

    # ---- Logging ----
    def log(self, msg: str) -> None:
        print(f"[{time.perf_counter() - self.start:7.1f} s] {msg}", file=self._log,
              flush=True)

    # ---- Renders ----
    def job(self, job, keep: bool = True):
        """``job``'s result (:class:`rtref.study.jobs.JobResult`): from the store where it
        finished before, else rendered (:func:`rtref.study.execute.execute`) and stored;
        ``keep=False``: rendered and not stored (many cheap renders, whose store would
        cost more disk than time)."""
        from rtref.study.execute import execute

        if self.store is not None and keep:
            done = self.store.get(job)
            if done is not None:
                return done
        if self.executor is not None:
            ((_, result),) = self.executor.map([job], execute)
        else:
            result = execute(job)
        self.jobs_run += 1
        if result.error is not None:
            from rtref.scene.errors import SceneError

            raise SceneError(result.error)
        if self.store is not None and keep:
            self.store.put(job, result)
        return result

    def _job_of(self, scene, integrator: str, spp: int, seed: int, options: dict):
        """The job rendering ``scene`` (None where it came from neither a file nor XML
        text, or changed since: :func:`rtref.validation.sources.source_of`)."""
        from rtref.validation.sources import source_of

        src = source_of(scene)
        if src is None:
            return None
        import hashlib

        from rtref.study.jobs import Job, mitsuba_version, scene_digest, version

        path, text = src
        key = path if path is not None else text
        if key not in self._digests:  # a scene's files are read once per run, not per render
            self._digests[key] = (scene_digest(path) if path is not None
                                  else hashlib.sha256(text.encode()).hexdigest()[:20])
        digest = self._digests[key]
        ver = mitsuba_version() if integrator.startswith("mitsuba:") else version()
        return Job(path if path is not None else f"xml-{digest}", digest, integrator,
                   tuple(sorted(options.items())), spp, None, seed, ver, source=text)

    def rtref(self, scene, keep: bool = True, **options) -> tuple[Estimate, dict]:
        """An rtref render as an :class:`Estimate` (film mean, variance of the mean,
        n = spp) and its timing: ``wall``, ``compile`` and ``execute`` seconds. A scene
        from a file or XML text is rendered as a job (:meth:`job`; ``keep`` as there)."""
        from rtref.rendering.options import resolve_options
        from rtref.rendering.render import render_result

        given = {k: v for k, v in options.items() if v is not None}
        o = resolve_options(scene, **given)
        rest = {k: v for k, v in given.items() if k not in ("integrator", "spp", "seed")}
        job = self._job_of(scene, o.integrator, o.spp, o.seed, rest)
        if job is not None:
            r = self.job(job, keep)
            var = (np.zeros_like(r.mean, dtype=np.float64) if r.variance is None
                   else np.asarray(r.variance, dtype=np.float64))
            dof = max(float(r.dof) if r.dof is not None else r.spp - 1.0, 1.0)
            timing = {"wall": r.seconds + r.compile_seconds, "compile": r.compile_seconds,
                      "execute": max(r.seconds, 1e-9)}
            return Estimate(np.asarray(r.mean, dtype=np.float64), var, max(int(r.spp), 2),
                            dof=dof), timing
        r = render_result(scene, **options)
        mean = np.asarray(r.film.image, dtype=np.float64)
        var = np.asarray(r.film.variance, dtype=np.float64)
        tm = r.film.timing  # timed as a job is (rtref.study.execute)
        timing = {"wall": float(tm.wall), "compile": float(tm.compile),
                  "execute": float(max(tm.execute, 1e-9))}
        dof = max(r.film.variance_dof, 1.0)
        return Estimate(mean, var, max(int(r.film.spp), 2), dof=dof), timing

    def rtref_estimate(self, scene, **options) -> tuple[Estimate, dict]:
        """Like :meth:`rtref`, but for photon mapping and SPPM the mean of
        ``budget.biased_replicas`` renders with seeds ``seed, seed + 1000, ...`` and their
        sample variance: SPPM reports no variance (it is not an average of samples) and
        photon mapping's film variance is that of the eye rays for one photon map,
        blind to the photon map's own noise."""

        integ = options.get("integrator")
        if integ not in BIASED:
            return self.rtref(scene, **options)
        seed = options.pop("seed", 0)
        renders, wall = [], 0.0
        for s in range(self.budget.biased_replicas):
            est, t = self.rtref(scene, seed=seed + 1000 * s, **options)
            renders.append(est.mean)
            wall += t["wall"]
        return Estimate.from_renders(renders), {"wall": wall, "execute": wall,
                                                "compile": 0.0}

    def mitsuba(self, scene, key: str, width: int, height: int, spp: int,
                replicas: int, max_depth: int) -> Estimate | None:
        """Mitsuba 3's ``path`` on the converted scene: ``replicas`` independent renders
        (seeds 0 .. replicas-1) of ``spp`` samples each, as an Estimate with n = replicas;
        None (with the reason in ``self.cache[key + ':why']``) where the conversion is
        not exact. Cached by ``key``."""
        ck = (key, width, height, spp, replicas, max_depth)
        if ck in self.cache:
            return self.cache[ck]
        import mitsuba as mi

        from rtref.convert import convert

        if mi.variant() is None:
            mi.set_variant("llvm_ad_rgb")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c = convert(scene, integrator="path", aa="stochastic", width=width,
                        height=height, spp=spp, max_depth=max_depth, plugins=True)
        if not c.exact:
            self.cache[ck] = None
            self.cache[key + ":why"] = c.warnings
            return None
        t0 = time.perf_counter()
        reps = self.mitsuba_renders(scene, "path", {"width": width, "height": height,
                                                    "max_depth": max_depth}, spp,
                                    range(replicas))
        if reps is None:
            ms = mi.load_dict(c.to_dict())
            reps = [np.asarray(mi.render(ms, spp=spp, seed=s), dtype=np.float64)
                    for s in range(replicas)]
        self.timings[f"mitsuba {key}"] = time.perf_counter() - t0
        est = Estimate.from_renders(reps)
        self.cache[ck] = est
        return est

    def mitsuba_renders(self, scene, integrator: str, options: dict, spp: int,
                        seeds) -> list[np.ndarray] | None:
        """Mitsuba's ``integrator`` on the converted scene at ``spp``, one render per
        seed, as jobs (:func:`rtref.study.execute.mitsuba_tree`; ``options``: width,
        height, max_depth, and ``light_spheres`` for point lights as spheres); None for
        a scene that cannot be a job."""
        jobs = [self._job_of(scene, f"mitsuba:{integrator}", spp, s, options) for s in seeds]
        if not jobs or jobs[0] is None:
            return None
        return [np.asarray(self.job(j).mean, dtype=np.float64) for j in jobs]

    def compare(self, test: Estimate, ref: Estimate, **kw) -> Comparison:
        return compare(test, ref, alpha=self.budget.alpha, **kw)

    # ---- Images for the HTML ----
    def png(self, name: str, image: np.ndarray, exposure: float = 0.0) -> str:
        """Write a linear (H, W, 3) image as an sRGB PNG under img/; returns its
        relative path."""
        from rtref.io.images import to_srgb8

        return self._save(name, to_srgb8(image, exposure))

    def png_raw(self, name: str, image: np.ndarray) -> str:
        """Write a display image with values in [0, 1] (no transfer function)."""
        return self._save(name, np.clip(np.asarray(image) * 255 + 0.5, 0, 255).astype(
            np.uint8))

    def _save(self, name: str, rgb8: np.ndarray) -> str:
        from PIL import Image

        rel = f"img/{_slug(name)}.png"
        Image.fromarray(np.ascontiguousarray(rgb8)).save(self.out / rel, optimize=True)
        return rel

    def figure(self, name: str, fig) -> str:
        """Save a matplotlib figure as a PNG under img/; returns its relative path."""
        import matplotlib.pyplot as plt

        rel = f"img/{_slug(name)}.png"
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=80, bbox_inches="tight")
        plt.close(fig)
        (self.out / rel).write_bytes(buf.getvalue())
        return rel


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


# ---- HTML pieces ----
def esc(x) -> str:
    return html.escape(str(x))


def img_tag(src: str, title: str = "", width: int = 128) -> str:
    return (f'<figure><img src="{esc(src)}" width="{width}" class="px" alt="{esc(title)}">'
            f'<figcaption>{esc(title)}</figcaption></figure>')


def histogram_svg(p: np.ndarray, bins: int = 20, w: int = 120, h: int = 40) -> str:
    """An inline SVG bar chart of p-values on [0, 1] (flat under agreement); the line is
    the uniform density."""
    p = np.asarray(p, dtype=np.float64).ravel()
    p = p[np.isfinite(p)]
    if p.size == 0:
        return ""
    counts, _ = np.histogram(p, bins=bins, range=(0, 1))
    expect = p.size / bins
    top = max(counts.max(), 2 * expect)
    bw = w / bins
    bars = "".join(
        f'<rect x="{i * bw:.1f}" y="{h - c / top * h:.1f}" width="{bw - 1:.1f}" '
        f'height="{c / top * h:.1f}" fill="#4a7"/>' for i, c in enumerate(counts))
    y = h - expect / top * h
    return (f'<svg width="{w}" height="{h}" class="hist"><title>per-pixel p-values, '
            f'{bins} bins</title>{bars}<line x1="0" x2="{w}" y1="{y:.1f}" y2="{y:.1f}" '
            f'stroke="#c33" stroke-dasharray="2"/></svg>')


def status_cell(v: Verdict) -> str:
    return f'<td class="{esc(v.status)}">{esc(v.status)}</td>'


def fmt(x, digits: int = 3) -> str:
    if x is None:
        return ""
    if isinstance(x, float):
        if not np.isfinite(x):
            return str(x)
        return f"{x:.{digits}g}"
    return esc(x)
