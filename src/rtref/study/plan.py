"""What a comparison renders: the jobs of ``rtref validate SCENE... [options]``.

Per scene: the reference's jobs, every integrator at every budget and seed (the
*runs*), and the renders the verdicts need besides:

- **The reference** (``--reference``): ``mitsuba:NAME@SPP`` or ``rtref:NAME@SPP``,
  ``SPP`` samples in all, as :data:`REF_REPLICAS` independent renders of ``SPP / 16``
  (their mean and its variance over the replicas are the reference: 15 degrees of
  freedom per pixel, for either renderer), or an EXR with ``--reference-var``.
  By default it is chosen per scene as the validation suite chooses it
  (:func:`rtref.validation.caustic_refs.choose_reference`): Mitsuba's ``path`` where it
  has every light path class of the scene, its light tracer where the camera sees no
  specular surface, else Mitsuba's path tracer with every point light a small emitting
  sphere at two radii, extrapolated to radius 0; the report says which and why. Its spp
  is :func:`default_reference_spp`.
- **Verdict references**: an integrator that computes only some of the scene's light
  paths is judged against a reference of those paths (its errors are still measured
  against the full reference): Whitted's integrator against rtref's path tracer on
  Whitted's paths (``subset="whitted"``); the path tracers (rtref's ``path``, Mitsuba's
  ``path``) on a scene with point-light caustics against Mitsuba's ``path``, which
  misses the same paths.
- **Light path classes** (``--paths EXPR``, repeatable): the scene again with every job
  restricted to the class (the render option ``paths``), rtref's path tracer (or the
  ``rtref:NAME`` of ``--reference``) as its reference and rtref's integrators alone
  (Mitsuba cannot restrict its paths). An integrator that does not estimate the class
  fails its job with the reason, reported once.
- **Bias renders**: photon mapping and SPPM are consistent but biased, and their verdict
  is the suite's multi-budget test (:mod:`rtref.validation.bias_model`): the same seeds
  at budgets ``n``, ``4 n``, ``16 n`` (photons for ``photon``, at the smallest spp budget,
  the maximum search distance halved at each step; passes for ``sppm``, from the
  smallest budget). It needs two seeds or more.

Seeds: run ``i`` of ``--seeds N`` uses seed ``i``; references use seeds from
:data:`REFERENCE_SEED` on, so that no reference shares random numbers with a run of the
same renderer.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from rtref.scene.errors import SceneError
from rtref.study.jobs import Job, mitsuba_version, scene_digest, version

__all__ = ["REF_REPLICAS", "Plan", "ReferenceSpec", "ScenePlan", "Study",
           "default_reference_spp", "parse_budgets", "parse_reference", "plan"]

REF_REPLICAS = 16
REFERENCE_SEED = 1_000_000
BIAS_FACTOR = 4  # the multi-budget test's ratio (rtref.validation.bias_model.FACTOR)
PATH_TRACERS = ("path", "mitsuba:path")
BIASED = ("photon", "sppm")


@dataclass(frozen=True)
class ReferenceSpec:
    """``kind``: ``mitsuba``, ``rtref``, ``exr`` or ``auto``; ``integrator`` and ``spp``
    for renders; ``path`` and ``var`` for an EXR."""

    kind: str
    integrator: str | None = None
    spp: int | None = None
    path: str | None = None
    var: str | None = None


@dataclass
class Study:
    """The command's arguments, checked."""

    scenes: list[str]
    integrators: list[str] | None = None  # None: the default list
    spp: list[int] | None = None
    budgets: list[float] | None = None  # seconds
    seeds: int = 1
    reference: ReferenceSpec = field(default_factory=lambda: ReferenceSpec("auto"))
    width: int | None = None
    height: int | None = None
    max_depth: int | None = None
    alpha: float = 0.01
    paths: list[str] = field(default_factory=list)  # light path classes compared apart
    # Read files outside a scene's folder (Mitsuba scenes often share a ../common one).
    allow_outside_paths: bool = False


@dataclass
class ScenePlan:
    """One scene's jobs, by what they are for."""

    scene: str
    options: dict  # width, height, max_depth
    reference: list[Job]
    reference_kind: str  # path, ptracer, spheres, or the user's spec
    reference_why: str
    runs: list[Job]
    verdict_refs: dict = field(default_factory=dict)  # integrator -> (jobs, why)
    bias: dict = field(default_factory=dict)  # integrator -> (budgets, [[job per seed]])
    warnings: list[str] = field(default_factory=list)
    sphere_fractions: tuple = ()
    paths: str | None = None  # a light path expression: this class of paths alone

    @property
    def label(self) -> str:
        """The scene as the report names it: the path, and the class for ``--paths``."""
        return self.scene if self.paths is None else f"{self.scene} [paths {self.paths}]"


@dataclass
class Plan:
    study: Study
    scenes: list[ScenePlan]

    def jobs(self) -> list[Job]:
        """Every job once (the same render for two purposes is one job), references
        first so that a run stopped early has what every verdict needs."""
        seen, out = set(), []
        for sp in self.scenes:
            groups = [sp.reference, *[j for j, _ in sp.verdict_refs.values()], sp.runs,
                      *[[j for seed in s for j in seed] for _, s in sp.bias.values()]]
            for group in groups:
                for j in group:
                    if j.key() not in seen:
                        seen.add(j.key())
                        out.append(j)
        return out


def parse_budgets(text: str, what: str) -> list:
    """``--spp 4,16`` -> [4, 16]; ``--budgets 2s,8s`` -> [2.0, 8.0] (seconds)."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise SceneError(f"--{what}: expected a comma-separated list, found {text!r}")
    out = []
    for t in items:
        if what == "spp":
            if not t.isdigit() or int(t) < 1:
                raise SceneError(f"--spp: {t!r} is not a positive integer")
            out.append(int(t))
        else:
            m = re.fullmatch(r"(\d+(?:\.\d*)?|\.\d+)\s*(s|ms|min)?", t)
            if not m or float(m.group(1)) <= 0:
                raise SceneError(f"--budgets: {t!r} is not a wall time such as 2s, 500ms "
                                 "or 1min")
            scale = {"s": 1.0, None: 1.0, "ms": 1e-3, "min": 60.0}[m.group(2)]
            out.append(float(m.group(1)) * scale)
    return sorted(set(out))


def parse_reference(text: str | None, var: str | None) -> ReferenceSpec:
    if text is None:
        if var is not None:
            raise SceneError("--reference-var needs --reference FILE.exr")
        return ReferenceSpec("auto")
    if text.lower().endswith(".exr"):
        if var is None:
            raise SceneError(f"--reference {text}: an EXR reference needs --reference-var "
                             "(the variance of its pixel means)")
        return ReferenceSpec("exr", path=text, var=var)
    m = re.fullmatch(r"(mitsuba|rtref):([A-Za-z_][\w-]*)@(\d+)", text)
    if not m or int(m.group(3)) < 1:
        raise SceneError(f"--reference {text!r}: expected mitsuba:NAME@SPP, rtref:NAME@SPP "
                         "or an .exr file")
    if var is not None:
        raise SceneError("--reference-var goes with an EXR reference only")
    kind, name, spp = m.group(1), m.group(2), int(m.group(3))
    if kind == "rtref":
        _check_rtref_integrator(name, "--reference")
    return ReferenceSpec(kind, f"{name}" if kind == "rtref" else f"mitsuba:{name}", spp)


def _check_rtref_integrator(name: str, where: str) -> None:
    from rtref.integrators.registry import NAMES

    if name not in NAMES:
        raise SceneError(f"{where}: unknown integrator {name!r}; expected one of "
                         f"{', '.join(NAMES)} or mitsuba:NAME")


def parse_integrators(text: str) -> list[str]:
    out = []
    for t in (x.strip() for x in text.split(",")):
        if not t:
            continue
        if t.startswith("mitsuba:"):
            if not re.fullmatch(r"mitsuba:[A-Za-z_][\w-]*", t):
                raise SceneError(f"--integrators: {t!r} is not mitsuba:NAME")
        else:
            _check_rtref_integrator(t, "--integrators")
        if t not in out:
            out.append(t)
    if not out:
        raise SceneError("--integrators: expected a comma-separated list of integrators")
    return out


def default_integrators() -> list[str]:
    from rtref.integrators.registry import NAMES

    return [*NAMES, "mitsuba:path"]


def default_reference_spp(study: Study) -> int:
    """The reference's samples in all: 64 times the largest spp budget (at least 1024,
    at most 16384), so that its noise is an eighth of the best run's; 4096 for
    wall-time budgets."""
    if study.spp:
        return int(min(max(64 * max(study.spp), 1024), 16384))
    return 4096


def plan(study: Study) -> Plan:
    """The jobs of ``study`` (module docstring)."""
    from rtref.study.execute import load_scene

    scenes = []
    for path in study.scenes:
        if not Path(path).is_file():
            raise SceneError(f"{path}: no such scene file")
        scene = load_scene(path, None, study.allow_outside_paths)
        scenes.append(_scene_plan(study, path, scene))
        scenes += [_scene_plan(study, path, scene, expr) for expr in study.paths]
    return Plan(study, scenes)


def _scene_plan(study: Study, path: str, scene, paths: str | None = None) -> ScenePlan:
    """The jobs of one scene, or of one class of its light paths (``paths``: a light path
    expression; module docstring)."""
    from rtref.rendering.options import resolve_options

    o = resolve_options(scene, width=study.width, height=study.height,
                        max_depth=study.max_depth, paths=paths)
    opts = {"width": o.width, "height": o.height, "max_depth": o.max_depth,
            **({"paths": paths} if paths else {})}
    digest = scene_digest(path)
    rt, mv = version(), None
    # In every job's options, so that its worker loads the scene as the plan did.
    outside = {"allow_outside_paths": True} if study.allow_outside_paths else {}

    def job(integrator, spp=None, seconds=None, seed=0, role="test", **extra):
        nonlocal mv
        if integrator.startswith("mitsuba:"):
            mv = mv or mitsuba_version()
        return Job(path, digest, integrator,
                   tuple(sorted({**opts, **extra, **outside}.items())),
                   spp, seconds, seed, mv if integrator.startswith("mitsuba:") else rt,
                   role)

    def replicas(integrator, spp, **extra):
        each = max(1, spp // REF_REPLICAS)
        return [job(integrator, each, seed=REFERENCE_SEED + i, role="reference", **extra)
                for i in range(REF_REPLICAS)]

    ref_spp = study.reference.spp or default_reference_spp(study)
    spec = study.reference
    warnings: list[str] = []
    fractions: tuple = ()
    integrators = study.integrators or default_integrators()
    if paths is not None:
        # Mitsuba renders no light path expressions: the class's reference and runs are
        # rtref's.
        skipped = [i for i in integrators if i.startswith("mitsuba:")]
        integrators = [i for i in integrators if i not in skipped]
        if skipped:
            warnings.append(f"{', '.join(skipped)}: Mitsuba renders no light path "
                            "expressions, so not in this class's comparison")
        name = spec.integrator if spec.kind == "rtref" else "path"
        kind = f"rtref {name}"
        why = (f"rtref's {name} on the paths {paths} alone (Mitsuba cannot restrict "
               f"its paths), {REF_REPLICAS} renders of {max(1, ref_spp // REF_REPLICAS)} "
               "spp")
        ref = replicas(name, ref_spp)
    elif spec.kind == "auto":
        kind, why, warnings = _auto_reference(scene, opts)
        if kind == "spheres":
            from rtref.validation.caustic_refs import RADIUS_FRACTIONS

            fractions = RADIUS_FRACTIONS
            ref = [j for f in fractions for j in replicas("mitsuba:path", ref_spp,
                                                           light_spheres=f)]
        elif kind == "rtref path":
            ref = replicas("path", ref_spp)
        else:
            ref = replicas(f"mitsuba:{kind}", ref_spp)
        why += f"; {REF_REPLICAS} renders of {max(1, ref_spp // REF_REPLICAS)} spp"
    elif spec.kind == "exr":
        kind, why, ref = "exr", f"the user's EXR {spec.path} (variance {spec.var})", []
    else:
        kind = spec.integrator
        why = (f"as asked (--reference), {REF_REPLICAS} renders of "
               f"{max(1, spec.spp // REF_REPLICAS)} spp")
        ref = replicas(spec.integrator, spec.spp)
    budgets = study.spp or study.budgets
    runs = [job(i, spp=b if study.spp else None, seconds=None if study.spp else b, seed=s)
            for i in integrators for b in budgets for s in range(study.seeds)]
    sp = ScenePlan(path, opts, ref, kind, why, runs, warnings=warnings,
                   sphere_fractions=fractions, paths=paths)
    if "whitted" in integrators:
        sp.verdict_refs["whitted"] = (replicas("path", ref_spp, subset="whitted"),
                                      "rtref path on Whitted's light paths (subset "
                                      "whitted): Whitted's integrator computes only these")
    if kind in ("ptracer", "spheres") and paths is None:
        for i in integrators:
            if i in PATH_TRACERS:
                sp.verdict_refs[i] = (replicas("mitsuba:path", ref_spp),
                                      "Mitsuba path: a path tracer misses the point-light "
                                      "caustics (L S+ D ...) the full reference has")
    low = min(study.spp) if study.spp else o.spp
    for i in integrators:
        if i not in BIASED:
            continue
        from rtref.validation.biased import budget_options, levels_of

        # The verdict's budgets, as the suite's: n0 and 4, 16, ... times it, the maximum
        # search distance shrinking with the photons (budget_options).
        key = "photons" if i == "photon" else "spp"
        n0 = o.photons if i == "photon" else low
        base = {key: n0}
        budgets_b = [n0 * BIAS_FACTOR**j for j in range(levels_of(i))]
        extra = [{k: v for k, v in budget_options(i, base, n, o.radius).items()
                  if (k, v) != (key, n0) and k != "spp"} for n in budgets_b]
        jobs = [[job(i, spp=(n if i == "sppm" else low), seed=s, **x)
                 for n, x in zip(budgets_b, extra, strict=True)] for s in range(study.seeds)]
        sp.bias[i] = (budgets_b, jobs)
    return sp


def _auto_reference(scene, opts) -> tuple[str, str, list[str]]:
    """The default reference's kind and why, and the conversion's warnings."""
    import mitsuba as mi

    from rtref.convert import convert
    from rtref.validation import caustic_refs as cr

    if mi.variant() is None:
        mi.set_variant("llvm_ad_rgb")
    import warnings as w

    with w.catch_warnings():
        w.simplefilter("ignore")
        c = convert(scene, integrator="path", aa="stochastic", width=opts["width"],
                    height=opts["height"], spp=1, max_depth=opts["max_depth"], plugins=True)
    if not c.exact:
        return ("rtref path", "the scene's conversion for Mitsuba is approximate ("
                + "; ".join(str(x) for x in c.warnings) + "), so rtref's path tracer is "
                "the reference", list(map(str, c.warnings)))
    sees = bool(cr.camera_sees_specular(mi.load_dict(c.to_dict()), opts["width"],
                                        opts["height"]).any())
    kind, why = cr.choose_reference(scene, sees)
    return kind, why, []
