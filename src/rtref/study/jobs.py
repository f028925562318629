"""Renders as jobs: what a render is (:class:`Job`), what it gave (:class:`JobResult`) and
the folder that keeps results between runs (:class:`JobStore`).

A job is everything that decides a render's image: the scene's digest (its file and
every file it reads), the renderer and its version, the integrator, the options, the
budget and the seed. Its key is a digest of those, so a job run again with the same
inputs finds its result and is not rendered twice, while a changed scene, option or
renderer version is a new job.

A finished job is one folder under ``DIR/jobs/``: ``job.json`` (the job, timings, the
machine) and ``image.npz`` (the mean, and where the renderer gives one the variance of
each pixel's mean). It is written under a name beginning with ``.`` and renamed into
place when complete, so a job interrupted half-way leaves no entry, and a folder that
exists is a finished job (POSIX ``rename`` of a directory is atomic). The work in progress
of a process that was killed is removed by the next run (:meth:`JobStore.sweep`).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import shutil
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Job", "JobResult", "JobStore", "mitsuba_version", "scene_digest", "version"]

# The job record's layout; a store written by another layout is read as empty (its jobs
# are rendered again), never misread.
JOB_SCHEMA = 1


@dataclass(frozen=True)
class Job:
    """One render. ``integrator`` as the user gave it (``path``, ``mitsuba:path``);
    ``options``: render options (width, height, max_depth, ...) as a sorted tuple of
    pairs; exactly one of ``spp`` (samples per pixel; passes for SPPM) and ``seconds``
    (a wall-time budget) is set; ``role``: what the render is for (``test``,
    ``reference``, ``bias``), which does not change the image and so is not in the key."""

    scene: str  # the path as given
    scene_digest: str
    integrator: str
    options: tuple = ()
    spp: int | None = None
    seconds: float | None = None
    seed: int = 0
    version: str = ""
    role: str = field(default="test", compare=False)
    # The XML text of a scene that has no file (``scene`` then names it); its digest is
    # ``scene_digest``, so the text itself is not part of the key.
    source: str | None = field(default=None, compare=False, repr=False)

    @property
    def renderer(self) -> str:
        return "mitsuba" if self.integrator.startswith("mitsuba:") else "rtref"

    @property
    def budget(self) -> str:
        return f"{self.spp}spp" if self.spp is not None else f"{self.seconds:g}s"

    def key(self) -> str:
        """The entry's name: readable, and unique by a digest of everything that decides
        the image."""
        spec = json.dumps([JOB_SCHEMA, self.scene_digest, self.integrator,
                           list(map(list, self.options)), self.spp, self.seconds, self.seed,
                           self.version], sort_keys=True)
        digest = hashlib.sha256(spec.encode()).hexdigest()[:16]
        name = Path(self.scene).stem
        integ = self.integrator.replace(":", "-")
        return _slug(f"{name}-{integ}-{self.budget}-s{self.seed}-{digest}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["options"] = dict(self.options)
        return d


@dataclass
class JobResult:
    """What a job gave: ``mean`` (H, W, 3), ``variance`` of each pixel's mean or None
    (Mitsuba reports none), ``spp`` actually rendered, ``seconds`` (execution wall
    time, kernel compilation excluded), ``compile_seconds``, ``dof`` of the variance,
    and the machine it ran on."""

    mean: np.ndarray
    variance: np.ndarray | None
    spp: int
    seconds: float
    compile_seconds: float
    dof: float | None = None
    machine: dict = field(default_factory=dict)
    error: str | None = None  # the job failed on its own input: why (mean is empty)


class JobStore:
    """The finished jobs under ``folder`` (``DIR/jobs``)."""

    def __init__(self, folder) -> None:
        self.folder = Path(folder)  # made by the first put

    def path(self, job: Job) -> Path:
        return self.folder / job.key()

    def done(self, job: Job) -> bool:
        return (self.path(job) / "job.json").is_file()

    def entries(self) -> list[str]:
        """Names of the finished jobs (work in progress excluded)."""
        if not self.folder.is_dir():
            return []
        return sorted(p.name for p in self.folder.iterdir()
                      if not p.name.startswith(".") and not p.name.endswith(".tmp"))

    def sweep(self) -> int:
        """Remove the work in progress of writers that no longer run (a killed process
        leaves its half-written entry, ``.KEY.PID.XXXX``); returns how many. A live
        writer's, this process's included, is left alone."""
        if not self.folder.is_dir():
            return 0
        gone = 0
        for p in self.folder.iterdir():
            parts = p.name.rsplit(".", 2)
            if not p.name.startswith(".") or len(parts) != 3 or not parts[1].isdigit():
                continue
            try:
                os.kill(int(parts[1]), 0)
            except ProcessLookupError:
                shutil.rmtree(p, ignore_errors=True)
                gone += 1
            except PermissionError:  # another user's live process
                pass
        return gone

    def get(self, job: Job) -> JobResult | None:
        """The stored result, or None where the job has not finished."""
        entry = self.path(job)
        try:
            record = json.loads((entry / "job.json").read_text())
        except (OSError, ValueError):
            return None
        if record.get("schema") != JOB_SCHEMA:
            return None
        r = record["result"]
        mean = var = None
        if r.get("error") is None:
            with np.load(entry / "image.npz") as z:
                mean = z["mean"]
                var = z["variance"] if "variance" in z.files else None
        return JobResult(mean, var, r["spp"], r["seconds"], r["compile_seconds"],
                         r.get("dof"), record.get("machine", {}), r.get("error"))

    def put(self, job: Job, result: JobResult) -> None:
        """Store ``result`` as ``job``'s entry, atomically; an entry that already exists
        (another worker finished the same job) is kept, not duplicated."""
        target = self.path(job)
        self.folder.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.{os.getpid()}.", dir=self.folder))
        try:
            if result.error is None:
                arrays = {"mean": np.asarray(result.mean, np.float32)}
                if result.variance is not None:
                    arrays["variance"] = np.asarray(result.variance, np.float32)
                np.savez(tmp / "image.npz", **arrays)
            record = {"schema": JOB_SCHEMA, "job": job.to_dict(), "key": job.key(),
                      "machine": result.machine,
                      "result": {"spp": result.spp, "seconds": result.seconds,
                                 "compile_seconds": result.compile_seconds,
                                 "dof": result.dof, "error": result.error}}
            (tmp / "job.json").write_text(json.dumps(record, indent=1))
            tmp.chmod(0o755)
            try:
                os.rename(tmp, target)
            except OSError:
                if not self.done(job):
                    raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


@functools.cache
def version() -> str:
    """rtref's version and a digest of its source (every ``.py`` file of the package): a
    changed renderer is a new job, an edited document is not, and two different
    uncommitted states of the code never share results (a commit and a "dirty" flag
    would not tell them apart)."""
    import rtref

    root = Path(rtref.__file__).parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return f"rtref {rtref.__version__} src {h.hexdigest()[:16]}"


def mitsuba_version() -> str:
    import mitsuba

    return f"mitsuba {mitsuba.__version__}"


def scene_digest(path) -> str:
    """A digest of a scene file and the files it names (meshes, images, included scene
    files, and theirs): a change to any of them is a new scene. Files are found by their
    names appearing in the scene's text, beside the file or in a folder a Mitsuba file's
    ``<path value="...">`` adds (Mitsuba's file resolver), so the digest never misses one
    the scene reads by a plain name."""
    path = Path(path)
    h = hashlib.sha256(path.read_bytes())
    _named_files(path, [path.parent], h, {path.resolve()})
    return h.hexdigest()[:20]


def _named_files(path: Path, folders: list[Path], h, seen: set[Path]) -> None:
    """Hash into ``h`` the files named in ``path``'s text and found in ``folders`` (and
    those its ``<path>`` elements add); an included ``.xml`` file's named files too."""
    decoded = path.read_bytes().decode("utf-8", "replace")
    folders = folders + [path.parent / v for v in _PATH_ELEMENT.findall(decoded)]
    for attr in sorted(set(_quoted(decoded))):
        for folder in folders:
            candidate = folder / attr
            try:
                named = candidate.is_file()
                where = candidate.resolve() if named else None
            except OSError:  # not a name at all (a sampled spectrum's "400:0.04, ..." list)
                break
            if named:
                if where not in seen:
                    seen.add(where)
                    h.update(attr.encode())
                    h.update(hashlib.sha256(candidate.read_bytes()).digest())
                    if candidate.suffix.lower() == ".xml":  # an include: its own names
                        _named_files(candidate, folders + [candidate.parent], h, seen)
                break


_PATH_ELEMENT = re.compile(r"<path\s+value\s*=\s*[\"']([^\"']*)[\"']")


def _quoted(text: str) -> list[str]:
    out, q = [], None
    start = 0
    for i, c in enumerate(text):
        if q is None and c in "\"'":
            q, start = c, i + 1
        elif c == q:
            value = text[start:i]
            if "/" in value or "." in value:
                out.append(value)
            q = None
    return out


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
