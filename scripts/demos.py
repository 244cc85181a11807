"""Demonstrations at scale (``relopush demos``): one expert episode per task, resumable, in worker processes.

Each task records one episode (:func:`agents.demos.record_episode`) in a worker; the driver writes it to
``DIR/episodes/`` (atomically) and its row to ``DIR/index.csv`` as it arrives. A rerun skips the episodes already
recorded with the same settings, so an interrupted run resumes. When every episode of the run is there, the Minari
dataset is built and put in place (:func:`agents.demos.build_dataset`); an interrupted run builds none.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from agents.demos import (
    MINARI_DIR,
    DemoTask,
    EpisodeResult,
    build_dataset,
    check_dataset_id,
    default_dataset_id,
    episode_files,
    record_episode,
    save_episode,
)
from relopush_env.errors import RelopushError
from relopush_env.files import check_output_folder, prepare_dir
from scripts.batch import Backend
from scripts.tables import Table, open_table

#: Columns of index.csv.
INDEX_COLUMNS = (
    "key",
    "instance",
    "seed",
    "recorded",
    "success",
    "end",
    "steps",
    "return",
    "planning_time_s",
    "reason",
    "task_digest",
)


@dataclass(frozen=True)
class DemosOutcome:
    """What a demonstrations run did.

    Attributes:
        recorded: Episodes recorded in this call.
        skipped: Episodes recorded before.
        failed: Tasks without an episode (planning failed, or an error).
        episodes: Episodes in the dataset.
        steps: Steps in the dataset.
        successes: Episodes of the dataset that ended at the goal.
        dataset_id: The Minari dataset id (``None`` when no dataset was built).
        dataset_dir: The dataset's folder.
        out_dir: The output folder.
    """

    recorded: int
    skipped: int
    failed: int
    episodes: int
    steps: int
    successes: int
    dataset_id: str | None
    dataset_dir: Path | None
    out_dir: Path


def _failed(task: DemoTask, reason: str) -> EpisodeResult:
    return EpisodeResult(None, reason, 0.0)


def _row(task: DemoTask, result: EpisodeResult) -> dict[str, str]:
    ep = result.episode
    return {
        "key": task.key,
        "instance": task.instance,
        "seed": str(task.seed),
        "recorded": "1" if ep is not None else "0",
        "success": "1" if ep is not None and ep.success else "0",
        "end": str(ep.meta["end"]) if ep is not None else "",
        "steps": str(ep.n_steps) if ep is not None else "0",
        "return": f"{float(ep.rewards.sum()):.3f}" if ep is not None else "",
        "planning_time_s": f"{result.planning_time_s:.3f}",
        "reason": result.reason if ep is None else str(ep.meta["reason"]),
        "task_digest": task.digest(),
    }


def record_demos(
    tasks: Sequence[DemoTask],
    out_dir: str | Path,
    dataset_id: str | None = None,
    jobs: int = 1,
    progress: Callable[[int, int], object] | None = None,
    backend: Backend = "process",
    address: str | None = None,
) -> DemosOutcome:
    """Record the episodes of ``tasks`` (resumably) and build their Minari dataset (module docstring).

    Args:
        tasks: Episodes to record (:func:`push_tasks`, :func:`push_one_tasks`), all of one environment.
        out_dir: Output folder (created; reused to resume).
        dataset_id: Minari dataset id (default :func:`default_dataset_id`).
        jobs: Episodes at a time.
        progress: Called with (episodes finished, episodes to record) as episodes end.
        backend: ``process`` or ``ray`` (:mod:`scripts.batch`).
        address: Ray cluster address.

    Raises:
        RelopushError: Tasks of several environments, a bad dataset id, an output folder that cannot be written
            (``DIR/minari`` a symbolic link), a folder recorded with other settings, or another run writing the
            folder.
        KeyboardInterrupt: After keeping every finished episode (a rerun resumes); no dataset is built.
    """
    if not tasks:
        raise RelopushError("no episode to record")
    envs = {t.env_id for t in tasks}
    if len(envs) != 1:
        raise RelopushError(f"one environment per dataset, got {sorted(envs)}")
    env_id = tasks[0].env_id
    ds_id = check_dataset_id(dataset_id or default_dataset_id(env_id))
    out = prepare_dir(out_dir)
    folder = prepare_dir(out / "episodes")
    check_output_folder(out / MINARI_DIR)  # the dataset's place, before the first episode
    index = out / "index.csv"
    table: Table[DemoTask] = Table(
        index,
        INDEX_COLUMNS,
        "demonstrations index",
        key=lambda task: task.key,
        row_key=lambda row: row["key"],
        redo=lambda task, old: old["recorded"] == "1" and not all(f.is_file() for f in episode_files(folder, task.key)),
        same_inputs=lambda task, old: old["task_digest"] == task.digest(),
        conflict=lambda task: (
            f"{index}: episode {task.key} was recorded with other settings (environment, "
            "scenario, expert or planner); use another folder"
        ),
        files=lambda key: tuple(f"{folder.name}/{f.name}" for f in episode_files(folder, str(key))),
    )

    def saved(task: DemoTask, result: EpisodeResult) -> dict[str, str]:
        if result.episode is not None:
            save_episode(folder, result.episode)
        return _row(task, result)

    with open_table(table) as held:
        run = held.run(tasks, record_episode, _failed, to_row=saved, n_jobs=jobs, backend=backend, address=address,
                       progress=progress)  # fmt: skip
        keys = [t.key for t in tasks if run.rows[t.key]["recorded"] == "1"]
        failed = len(tasks) - len(keys)
        if not keys:
            return DemosOutcome(run.ran, run.skipped, failed, 0, 0, 0, None, None, out)
        # Still holding the table: no other run adds episodes while the dataset is made of them.
        dataset = build_dataset(out, ds_id, env_id, dict(tasks[0].env_kwargs), keys)
    steps = sum(int(run.rows[k]["steps"]) for k in keys)
    successes = sum(run.rows[k]["success"] == "1" for k in keys)
    return DemosOutcome(run.ran, run.skipped, failed, len(keys), steps, successes, ds_id, dataset, out)
