"""Instance families at the command line: generating witnessed families, counting certified-unsolvable draws.

``relopush families generate NAME`` generates every instance of a witnessed family (:mod:`planner.witness`) in
worker processes, one file per instance in a work folder (``WORK/NAME/<i>.json``, written atomically; a rerun
skips the instances done with the same settings, so an interrupted run resumes), then packs them into the
family's file (by default the shipped one, ``relopush_env/data/families/NAME.json.gz``).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from relopush_env.certificate import certify_unsolvable
from relopush_env.config import load_config
from relopush_env.errors import RelopushError
from relopush_env.families import FamilyConfig, load_family
from relopush_env.files import atomic_write_text, prepare_dir
from relopush_env.reading import parse_json, read_text
from relopush_env.witnessed import (
    WitnessedInstance,
    decode_instance,
    encode_instance,
    family_stats,
    shipped_path,
    write_witnessed,
)
from scripts.batch import Backend, Batch, counted, run_batch


@dataclass(frozen=True)
class GenerateJob:
    """One instance to generate.

    Attributes:
        family: The family.
        index: The instance index.
        path: Its file in the work folder.
    """

    family: FamilyConfig
    index: int
    path: Path


def _read_done(job: GenerateJob) -> WitnessedInstance | None:
    """The instance a work file holds, if it was generated with the family's current settings."""
    if not job.path.is_file():
        return None
    data = parse_json(read_text(job.path, RelopushError), str(job.path), RelopushError)
    if not isinstance(data, dict) or data.get("settings") != job.family.generation_digest():
        return None
    name = f"{job.family.name}#{job.index}"
    return decode_instance(data.get("instance"), name, job.family.robot_spec, str(job.path))


def generate_instance(job: GenerateJob) -> str:
    """Generate one instance and write its work file (a worker's task); returns ``""`` (failures raise)."""
    from planner.witness import generate_witnessed

    made = generate_witnessed(job.family, job.index)
    doc = {"settings": job.family.generation_digest(), "instance": encode_instance(made.instance)}
    atomic_write_text(job.path, json.dumps(doc, separators=(",", ":")) + "\n")
    return ""


@dataclass(frozen=True)
class GenerationOutcome:
    """What a generation run did.

    Attributes:
        ran: Instances generated in this call.
        skipped: Instances found done in the work folder.
        path: The family file written.
        stats: The family's statistics (``relopush_env.witnessed.family_stats``).
    """

    ran: int
    skipped: int
    path: Path
    stats: dict[str, object]


def generate_family(
    name: str,
    work_dir: str | Path,
    out: str | Path | None = None,
    jobs: int = 1,
    progress: Callable[[int, int], object] | None = None,
    backend: Backend = "process",
    address: str | None = None,
) -> GenerationOutcome:
    """Generate every instance of a witnessed family and write the family file (see the module docstring).

    Args:
        name: A shipped family (``dense-20``), or a family's YAML file (then ``out`` is required).
        work_dir: The work folder; instance ``i`` goes to ``work_dir/<family>/<i>.json``.
        out: The family file (default: the shipped file of the family).
        jobs: Worker processes.
        progress: Called with (instances done, instances to do) after each instance.
        backend: ``process`` or ``ray``.
        address: The Ray cluster to join (``ray`` only).

    Raises:
        RelopushError: Unknown or not witnessed family, a work folder that cannot be written, or instances that
            could not be generated (named, with the reason; the others are kept for the rerun).
    """
    if Path(name).suffix.lower() in (".yaml", ".yml"):
        family = load_config(FamilyConfig, "families", name)
        if out is None:
            raise RelopushError(f"{name}: a family of a file is not shipped: name the file to write with --out")
    else:
        family = load_family(name)
    if not family.is_witnessed:
        raise RelopushError(f"{name}: not a witnessed family (its goals are drawn when loaded; nothing to generate)")
    work = prepare_dir(Path(work_dir) / family.name)
    jobs_all = [GenerateJob(family, i, work / f"{i}.json") for i in range(family.size)]
    todo = [job for job in jobs_all if _read_done(job) is None]
    failures: list[str] = []

    def finish(job: GenerateJob, reason: str) -> None:
        if reason:
            failures.append(f"{family.name}#{job.index}: {reason}")

    run_batch(Batch(todo, generate_instance, counted(finish, len(todo), progress), lambda _, r: r), jobs, backend,
              address)  # fmt: skip
    if failures:
        raise RelopushError(f"{len(failures)} instance(s) not generated: " + "; ".join(failures[:5]))
    instances = []
    for job in jobs_all:
        done = _read_done(job)
        if done is None:
            raise RelopushError(f"{job.path}: missing after generation")
        instances.append(done)
    target = Path(out) if out is not None else shipped_path(family.name)
    path = write_witnessed(target, family.name, family.generation_digest(), instances)
    return GenerationOutcome(len(todo), len(jobs_all) - len(todo), path, family_stats(instances))


@dataclass(frozen=True)
class CertificateCount:
    """How many instances of a family the certificate of unsolvability proves unsolvable.

    Attributes:
        family: Family name.
        checked: Instances checked (the first ones).
        unsolvable: Indices proven unsolvable, each with its first reason. For an evaluation family these are the
            draws its loader replaces; what it holds is never among them.
    """

    family: str
    checked: int
    unsolvable: tuple[tuple[int, str], ...]


def count_unsolvable(name: str, limit: int | None = None) -> CertificateCount:
    """Check the first ``limit`` (default: up to 1000) instances of a family as drawn, before any is replaced.

    Raises:
        RelopushError: Unknown family.
    """
    family = load_family(name)
    n = min(family.size, 1000 if limit is None else limit)
    found = []
    for i in range(n):
        scenario = family.instance(i) if family.is_witnessed else family.first_placement(i)
        proof = certify_unsolvable(scenario)
        if proof:
            found.append((i, proof[0]))
    return CertificateCount(family.name, n, tuple(found))
