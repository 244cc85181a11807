"""Policy checkpoints: a trained policy kept small with its record, shipped in the package by name (DESIGN 6b).

A checkpoint is a folder of three files:

* ``policy.pt``: the ``state_dict`` of what inference needs (:data:`FORMATS`: the actor of a SAC + HER or
  behaviour-cloning model, the policy of a MaskablePPO model), read with ``weights_only=True``. An SB3
  ``model.zip`` also holds the critics, their targets and every optimiser's state, about twenty times more;
* ``checkpoint.json``: the kind, the environment, the architecture (the training settings that build a fresh model;
  for a MaskablePPO policy also the observation keys it reads, since Rearrange-v0 observes more than it once did),
  the training record (the exact commands with their wall and CPU time, the settings, the data, the seeds, the
  machine), the package versions and, once evaluated, the recorded evaluation (its command, the success with its
  Wilson 95 % interval, the paired comparison with the reference, the lengths, and the outcomes of the first units,
  which the tests measure again);
* ``README.md``: the same record in words, made from ``checkpoint.json`` by :func:`checkpoint_readme`.

:func:`export_checkpoint` makes one from a training folder (``relopush train-sac``, ``train-bc``,
``train-rearrange``); ``agents.evaluation.checkpoints.record_evaluation`` adds the evaluation. The checkpoints shipped
in the package live in ``agents/data/checkpoints/<name>/`` (:func:`shipped_checkpoints`): a shipped name, given as a
string without a slash, works wherever a model path does (:func:`checkpoint_folder`: ``load_policy("sac",
"sac-her-pushone")``; ``./NAME`` is the folder of that name instead), and alone as an agent of ``relopush evaluate``.
:func:`load_checkpoint` builds a fresh model of the recorded architecture on the recorded environment and loads the
weights into it, so ``load_policy`` returns the same type as for a ``model.zip`` (its ``predict`` is the trained
policy's; its critics, for SAC, are freshly initialised, as after behaviour cloning).
"""

from __future__ import annotations

import hashlib
import io
import json
import platform
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import metadata, resources
from pathlib import Path
from typing import Any, Literal

from agents.learning.policies import (
    KINDS,
    ModelError,
    PolicyKind,
    read_json,
    require_extra,
    torch_module,
    unreadable,
)
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_bytes, atomic_write_text, check_output_folder, replaced_folder

CheckpointKind = Literal["sac", "bc", "maskable-ppo"]
Level = Literal["low", "task"]

#: The files of a checkpoint folder.
META, WEIGHTS, README = "checkpoint.json", "policy.pt", "README.md"
FILES = (META, WEIGHTS, README)
#: The version of the checkpoint.json format.
FORMAT_VERSION = 1
#: A checkpoint's name: lower-case words of letters and digits joined by hyphens (an agent name of its own).
NAME = re.compile(r"[a-z0-9]+(-[a-z0-9]+)*")
#: The distributions whose versions a checkpoint records.
DISTRIBUTIONS = ("relopush", "torch", "stable-baselines3", "sb3-contrib", "gymnasium", "numpy", "pymunk")


@dataclass(frozen=True)
class KindFormat:
    """What a checkpoint of one kind keeps and where it comes from.

    Attributes:
        what: The kind's name in words.
        module: The attribute of the SB3 model whose ``state_dict`` is ``policy.pt``.
        record: The training folder's record file (settings, data, figures).
        level: The evaluation level of its policies (``low``: PushOne-v0 episodes; ``task``: Rearrange-v0 rooms).
        made_by: The training command.
    """

    what: str
    module: str
    record: str
    level: Level
    made_by: str


#: The kinds of checkpoint (a behaviour-cloning model is a SAC model: ``sac`` loads it too).
FORMATS: dict[CheckpointKind, KindFormat] = {
    "sac": KindFormat("SAC + HER", "actor", "config.json", "low", "relopush train-sac"),
    "bc": KindFormat("behaviour cloning", "actor", "bc.json", "low", "relopush train-bc"),
    "maskable-ppo": KindFormat("MaskablePPO", "policy", "run.json", "task", "relopush train-rearrange"),
}


@dataclass(frozen=True)
class Checkpoint:
    """A checkpoint folder, its record read.

    Attributes:
        name: The folder's name (a shipped checkpoint's agent name).
        folder: The folder.
        kind: Its kind.
        meta: The content of ``checkpoint.json``.
    """

    name: str
    folder: Path
    kind: CheckpointKind
    meta: dict[str, Any]

    @property
    def level(self) -> Level:
        """The evaluation level of its policy."""
        return FORMATS[self.kind].level

    @property
    def evaluation(self) -> dict[str, Any] | None:
        """The recorded evaluation (``None`` before ``relopush checkpoint record``)."""
        value = self.meta.get("evaluation")
        return value if isinstance(value, dict) else None


@dataclass(frozen=True)
class TrainingCommand:
    """A command that made a model, as run, with what it cost.

    Attributes:
        command: The command line (``relopush ...``).
        wall_s: Its wall time, seconds.
        cpu_s: Its CPU time (user and system, its child processes included), seconds.
    """

    command: str
    wall_s: float
    cpu_s: float


# --------------------------------------------------------------------------------------------------- names


def checkpoints_root() -> Path:
    """The folder of the checkpoints shipped in the package (``agents/data/checkpoints``)."""
    return Path(str(resources.files("agents").joinpath("data", "checkpoints")))


def shipped_checkpoints() -> tuple[Checkpoint, ...]:
    """The shipped checkpoints, by name.

    Raises:
        ModelError: A shipped folder whose ``checkpoint.json`` cannot be read.
    """
    root = checkpoints_root()
    folders = sorted(p for p in root.iterdir() if (p / META).is_file()) if root.is_dir() else []
    return tuple(read_checkpoint(p) for p in folders)


def shipped_names(level: Level | None = None) -> tuple[str, ...]:
    """The names of the shipped checkpoints (of one evaluation level, or all)."""
    return tuple(c.name for c in shipped_checkpoints() if level is None or c.level == level)


def shipped_folder(path: str | Path) -> Path | None:
    """The folder of a shipped checkpoint when ``path`` is its name, a string without a slash; else ``None``."""
    if not isinstance(path, str) or "/" in path or not NAME.fullmatch(path):
        return None
    folder = checkpoints_root() / path
    return folder if (folder / META).is_file() else None


def is_checkpoint(path: str | Path) -> bool:
    """Whether ``path`` names a checkpoint: a shipped name, or a folder holding ``checkpoint.json``."""
    return shipped_folder(path) is not None or (Path(path) / META).is_file()


def checkpoint_folder(kind: PolicyKind, path: str | Path) -> Path | None:
    """The checkpoint folder ``path`` names for a model of ``kind`` (``None``: not a checkpoint).

    Raises:
        ModelError: A checkpoint of another kind (a behaviour-cloning checkpoint is a SAC model too), or one whose
            record or weights are missing.
    """
    folder = shipped_folder(path)
    if folder is None:
        if not (Path(path) / META).is_file():
            return None
        folder = Path(path)
    found = read_checkpoint(folder)
    if kind != found.kind and not (kind == "sac" and found.kind == "bc"):
        raise ModelError(f"{path}: a {FORMATS[found.kind].what} checkpoint, not a {KINDS[kind].what}")
    if not (folder / WEIGHTS).is_file():
        raise ModelError(f"{folder}: no {WEIGHTS} beside {META} (relopush checkpoint export)")
    return folder


def read_checkpoint(folder: str | Path) -> Checkpoint:
    """A checkpoint folder's record, checked for what loading needs.

    Raises:
        ModelError: ``checkpoint.json`` missing, unreadable, of another format version, of an unknown kind, or
            without its environment or architecture.
    """
    p = Path(folder)
    file = p / META
    if not file.is_file():
        raise ModelError(f"{p}: no checkpoint (expected {' and '.join(FILES[:2])}; relopush checkpoint export)")
    try:
        meta = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{file}: unreadable checkpoint: {' '.join(str(exc).split())}") from None
    if not isinstance(meta, dict):
        raise ModelError(f"{file}: unreadable checkpoint: expected a JSON object, got {type(meta).__name__}")
    if meta.get("format") != FORMAT_VERSION:
        raise ModelError(f"{file}: format: expected {FORMAT_VERSION}, got {meta.get('format')!r}")
    kind = meta.get("kind")
    if kind not in FORMATS:
        raise ModelError(f"{file}: kind: expected one of {', '.join(FORMATS)}, got {kind!r}")
    model = meta.get("model")
    if (
        not isinstance(model, dict)
        or not isinstance(model.get("env_id"), str)
        or not all(isinstance(model.get(k), dict) for k in ("env_kwargs", "architecture"))
    ):
        raise ModelError(f"{file}: model: expected env_id, env_kwargs and architecture")
    return Checkpoint(p.name, p, kind, meta)


def checkpoint_digest(folder: Path) -> str:
    """A short hash of what makes a checkpoint's actions: its weights' bytes and its ``model`` record.

    The rest of ``checkpoint.json`` (the training record, the evaluation) is left out, so recording an evaluation
    keeps the identity of the rows it was measured from.

    Raises:
        ModelError: A file that cannot be read.
    """
    found = read_checkpoint(folder)
    digest = hashlib.sha256(json.dumps(found.meta["model"], sort_keys=True).encode())
    try:
        digest.update(b"\0" + (folder / WEIGHTS).read_bytes())
    except OSError as exc:
        raise unreadable(found.kind, folder / WEIGHTS, exc.strerror or exc) from None
    return digest.hexdigest()[:16]


# --------------------------------------------------------------------------------------------------- loading


def _sac_config(architecture: Mapping[str, Any]) -> Any:
    from agents.learning.rl import SacHerConfig

    return SacHerConfig(**{**architecture, "net_arch": tuple(architecture["net_arch"])})


def _rearrange_config(architecture: Mapping[str, Any]) -> Any:
    from agents.learning.task_policy import RearrangeTrainConfig

    return RearrangeTrainConfig(**{**architecture, "net_arch": tuple(architecture["net_arch"])})


#: What Rearrange-v0 observed before it observed ``relations``: a MaskablePPO checkpoint that records no
#: ``model.observation`` was trained on these keys, and its fresh model is made on them.
EARLY_REARRANGE_OBSERVATION = ("boxes", "valid", "realisable")


def _fresh_model(found: Checkpoint) -> Any:
    """A new model of the recorded architecture on the recorded environment (what the weights go into)."""
    model = found.meta["model"]
    try:
        if found.kind == "maskable-ppo":
            from agents.learning.task_policy import make_maskable_ppo
            from agents.rearrange import RearrangeEnv

            config = _rearrange_config(model["architecture"])
            env: Any = RearrangeEnv(**dict(model["env_kwargs"]))
            keys = list(model.get("observation", EARLY_REARRANGE_OBSERVATION))
            if set(keys) != set(env.observation_space.spaces):
                from gymnasium.wrappers import FilterObservation

                env = FilterObservation(env, keys)
            return make_maskable_ppo(env, config)
        import gymnasium as gym

        import relopush_env  # noqa: F401  (registers the environments)
        from agents.learning.rl import make_sac_her

        config = _sac_config(model["architecture"])
        return make_sac_her(gym.make(model["env_id"], **dict(model["env_kwargs"])), config)
    except (KeyError, TypeError, ValueError, RelopushError) as exc:
        raise unreadable(found.kind, found.folder / META, f"architecture: {exc}") from None


def load_checkpoint(
    folder: Path, kind: PolicyKind, env_id: str | None = None, env_kwargs: Mapping[str, Any] | None = None
) -> Any:
    """The model of a checkpoint folder: a fresh model of its architecture with its weights loaded.

    Args:
        folder: The folder (:func:`checkpoint_folder`).
        kind: The kind asked for (``sac``, ``bc`` or ``maskable-ppo``; its message names it).
        env_id: The environment the caller evaluates on, checked against the recorded one (``None``: the recorded).
        env_kwargs: Its keyword arguments (``None``: the recorded).

    Returns:
        An SB3 ``SAC`` or an sb3-contrib ``MaskablePPO``.

    Raises:
        ModelError: Another environment than the recorded one, unreadable weights, or weights of another
            architecture than ``checkpoint.json`` describes.
    """
    found = read_checkpoint(folder)
    model = found.meta["model"]
    if env_id is not None and (env_id, dict(env_kwargs or {})) != (model["env_id"], model["env_kwargs"]):
        raise ModelError(f"{folder}: a checkpoint of {model['env_id']} {json.dumps(model['env_kwargs'])}, not of "
                         f"{env_id} {json.dumps(dict(env_kwargs or {}))}")  # fmt: skip
    torch = torch_module(f"a {FORMATS[found.kind].what} checkpoint")
    require_extra(f"a {FORMATS[found.kind].what} checkpoint", "sb3_contrib" if kind == "maskable-ppo" else "torch")
    fresh = _fresh_model(found)
    file = folder / WEIGHTS
    try:
        state = torch.load(file, weights_only=True)
    except Exception as exc:  # torch's unpickler raises what the bytes happen to trigger (IndexError, KeyError, ...)
        raise unreadable(kind, file, f"not torch weights ({type(exc).__name__}: {exc})") from None
    try:
        getattr(fresh, FORMATS[found.kind].module).load_state_dict(state)
    except (RuntimeError, TypeError, AttributeError) as exc:
        first = next((line.strip() for line in str(exc).splitlines()[1:] if line.strip()), str(exc))
        raise unreadable(kind, file, f"weights of another architecture than {META} describes ({first})") from None
    fresh.policy.set_training_mode(False)
    return fresh


# --------------------------------------------------------------------------------------------------- export


def _json(file: Path, kind: CheckpointKind) -> dict[str, Any]:
    if not file.is_file():
        raise ModelError(f"{file.parent}: no {file.name} (the record of {FORMATS[kind].made_by})")
    return read_json(kind, file)


def _sac_curve(folder: Path) -> list[dict[str, str]]:
    """The rows of a ``relopush train-sac`` curve (``curve.csv``), as written."""
    import csv

    file = folder / "curve.csv"
    if not file.is_file():
        return []
    with file.open(encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def training_record(kind: CheckpointKind, folder: Path) -> dict[str, Any]:
    """What a training folder records, sorted for a checkpoint: model, settings, data, seeds and figures.

    Raises:
        ModelError: The folder has no record of the command that trains ``kind``, or one without its keys.
    """
    record = _json(folder / FORMATS[kind].record, kind)
    try:
        if kind == "sac":
            settings = record
            env_id, env_kwargs, architecture = record["env_id"], record["env_kwargs"], record
            data = None
            seeds = {"training": record["seed"],
                     "curve": {"first": record["eval_seed"], "count": record["eval_episodes"]}}  # fmt: skip
            figures: dict[str, Any] = {"curve": _sac_curve(folder)}
        elif kind == "bc":
            settings = record["config"]
            env_id, env_kwargs, architecture = record["env_id"], record["env_kwargs"], record["sac"]
            data = record["data"]
            seeds = {"training": settings["seed"],
                     "curve": {"first": settings["curve_seed"], "count": settings["curve_episodes"]},
                     "final": {"first": settings["eval_seed"], "count": settings["eval_episodes"]}}  # fmt: skip
            figures = {k: record[k] for k in ("evaluation", "train_time_s", "curve")}
        else:
            settings = record["config"]
            env_id, env_kwargs, architecture = "relopush/Rearrange-v0", settings["env_kwargs"], settings
            data = {"pool": env_kwargs.get("scenario", "configs/env/rearrange.yaml"),
                    "evaluation": settings["eval_scenarios"], "cloned_choices": record["bc_pairs"]}  # fmt: skip
            seeds = {"training": settings["seed"]}
            figures = {k: record[k] for k in ("planner", "random", "curve", "minutes")}
    except (KeyError, TypeError) as exc:
        raise unreadable(kind, folder / FORMATS[kind].record, f"no {exc}") from None
    model = {"env_id": env_id, "env_kwargs": env_kwargs, "architecture": architecture}
    return {"model": model, "settings": settings, "data": data, "seeds": seeds, "figures": figures,
            "command": record.get("command") or None}  # fmt: skip


def versions() -> dict[str, str]:
    """The versions of Python and of the packages a checkpoint depends on (those installed)."""
    found = {"python": platform.python_version()}
    for name in DISTRIBUTIONS:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return found


def export_checkpoint(
    kind: CheckpointKind,
    model_dir: str | Path,
    out_dir: str | Path,
    description: str,
    commands: Sequence[TrainingCommand],
    machine: str,
) -> Checkpoint:
    """Make a checkpoint folder from a training folder: the inference weights, the record and its README.

    Args:
        kind: ``sac`` (a ``relopush train-sac`` folder), ``bc`` (``train-bc``) or ``maskable-ppo``
            (``train-rearrange``).
        model_dir: The training folder (its ``model.zip`` and its record).
        out_dir: The checkpoint folder, replaced as a whole (its name is the checkpoint's).
        description: A sentence or two on what the policy is.
        commands: Every command that made the model, in order (a dataset's, then the training's), as run, with
            what each cost.
        machine: The machine and its load during the commands.

    Raises:
        ModelError: No model or record in ``model_dir``.
        RelopushError: A bad name, no command, or an output folder that cannot be replaced.
    """
    from agents.learning.policies import load_policy

    out = check_output_folder(out_dir, FILES)
    name = Path(out).name
    if not NAME.fullmatch(name):
        raise RelopushError(f"{out}: a checkpoint's name is lower-case letters and digits joined by hyphens")
    if not commands or not description.strip() or not machine.strip():
        raise RelopushError("a checkpoint records its commands, a description and the machine")
    if not all(c.command.startswith("relopush ") for c in commands):
        raise RelopushError("a checkpoint's commands are relopush commands, as run ('relopush train-sac ...')")
    folder = Path(model_dir)
    record = training_record(kind, folder)
    model = record.pop("model")
    recorded = record.pop("command")
    if recorded is not None and recorded not in [c.command for c in commands]:
        raise RelopushError(f"{folder}: trained by {recorded!r}, which is not one of the commands given")
    sb3 = load_policy(kind, folder, model["env_id"], model["env_kwargs"]) if kind == "sac" else (
        load_policy(kind, folder))  # fmt: skip
    if kind == "maskable-ppo":
        model["observation"] = sorted(sb3.observation_space.spaces)
    torch = torch_module(f"a {FORMATS[kind].what} checkpoint")
    module = getattr(sb3, FORMATS[kind].module)
    buf = io.BytesIO()
    torch.save(module.state_dict(), buf)
    weights = buf.getvalue()
    parameters = sum(int(p.numel()) for p in module.parameters())
    meta = {
        "format": FORMAT_VERSION,
        "name": name,
        "kind": kind,
        "description": " ".join(description.split()),
        "model": model,
        "weights": {"file": WEIGHTS, "module": FORMATS[kind].module, "bytes": len(weights), "parameters": parameters},
        "training": {
            "commands": [{"command": c.command, "wall_s": c.wall_s, "cpu_s": c.cpu_s} for c in commands],
            "wall_s": sum(c.wall_s for c in commands),
            "cpu_s": sum(c.cpu_s for c in commands),
            "machine": " ".join(machine.split()),
            "folder": str(folder),
            **record,
        },
        "versions": versions(),
        "evaluation": None,
    }
    with replaced_folder(out, FILES) as build:
        atomic_write_bytes(build / WEIGHTS, weights)
        write_record(build, meta)
    return read_checkpoint(out)


def write_record(folder: Path, meta: Mapping[str, Any]) -> None:
    """Write ``checkpoint.json`` and the ``README.md`` made from it, each atomically."""
    atomic_write_text(folder / META, json.dumps(meta, indent=1) + "\n")
    atomic_write_text(folder / README, checkpoint_readme(meta))


# --------------------------------------------------------------------------------------------------- README


def _pct(rate: float) -> str:
    return f"{100.0 * rate:.1f} %"


def _interval(pair: Sequence[float]) -> str:
    return f"[{100.0 * pair[0]:.1f}, {100.0 * pair[1]:.1f}] %"


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def _minutes(seconds: float) -> str:
    return f"{seconds / 60.0:.1f} min"


def checkpoint_readme(meta: Mapping[str, Any]) -> str:
    """The README of a checkpoint folder: its record (``checkpoint.json``) in words and tables."""
    kind: CheckpointKind = meta["kind"]
    fmt, name, model, training = FORMATS[kind], meta["name"], meta["model"], meta["training"]
    load_kind = "sac" if kind == "bc" else kind
    lines = [
        f"# `{name}`: {fmt.what} on {model['env_id']}",
        "",
        meta["description"],
        "",
        "Made by `relopush checkpoint export` and `relopush checkpoint record` from the commands below; every figure",
        "here is in `checkpoint.json`. Load it by name:",
        "",
        "```python",
        "from agents.learning.policies import load_policy",
        "",
        f"# a {'MaskablePPO' if kind == 'maskable-ppo' else 'SAC'} model: predict(obs, deterministic=True) acts",
        f'model = load_policy("{load_kind}", "{name}")',
        "```",
        "",
        "## How it was made",
        "",
        "| command | wall | CPU |",
        "|---|---:|---:|",
        *(f"| `{c['command']}` | {_minutes(c['wall_s'])} | {_minutes(c['cpu_s'])} |" for c in training["commands"]),
        "",
        f"In all {_minutes(training['wall_s'])} of wall time and {_minutes(training['cpu_s'])} of CPU time. "
        f"Machine: {training['machine']}",
        "",
        f"Seeds: {json.dumps(training['seeds'])}. Settings and data: `checkpoint.json` (`training`). Versions: "
        + ", ".join(f"{k} {v}" for k, v in meta["versions"].items())
        + ".",
        "",
    ]
    lines += _evaluation_lines(meta.get("evaluation"), name)
    weights = meta["weights"]
    lines += [
        "## Files",
        "",
        f"* `{WEIGHTS}`: the `state_dict` of the model's `{weights['module']}` ({weights['parameters']:,} parameters,"
        f" {weights['bytes'] / 1000:.0f} kB), read with `weights_only=True` into a fresh model of the architecture"
        f" of `{META}`;",
        f"* `{META}`: the record (model, training, versions, evaluation);",
        f"* `{README}`: this file, made from `{META}`.",
        "",
    ]
    return "\n".join(lines)


def evaluation_units(evaluation: Mapping[str, Any]) -> str:
    """What a recorded evaluation ran on, in words: ``500 episodes``, ``the first 20 rooms of each target``."""
    if evaluation.get("limit") is None:
        return f"{evaluation['units']} {evaluation['unit']}"
    return f"{evaluation['units']} {evaluation['unit']}: the first {evaluation['limit']} of each target"


def evaluation_summary(evaluation: Mapping[str, Any] | None) -> str:
    """A recorded evaluation in one line: ``439/500 episodes of push-one: 87.8 %, Wilson 95 % [84.6, 90.4] %``."""
    if evaluation is None:
        return "not evaluated"
    s = evaluation["success"]
    return (f"{s['solved']} of {evaluation_units(evaluation)} of {evaluation['split']}: {_pct(s['rate'])}, "
            f"Wilson 95 % {_interval(s['wilson95'])}")  # fmt: skip


def _evaluation_lines(evaluation: Mapping[str, Any] | None, name: str) -> list[str]:
    if evaluation is None:
        return ["## Evaluation", "", "Not evaluated yet (`relopush checkpoint record`).", ""]
    unit, success = evaluation["unit"], evaluation["success"]
    lines = [
        f"## Evaluation: split `{evaluation['split']}` ({evaluation_units(evaluation)})",
        "",
        "```sh",
        evaluation["command"],
        "```",
        "",
        f"Machine: {evaluation['machine']}",
        "",
        f"| agent | seed | {unit} | solved | success | Wilson 95 % |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for run in evaluation["runs"]:
        agent = f"**{run['agent']}**" if run["agent"] == name else run["agent"]
        lines.append(f"| {agent} | {run['seed'] or '-'} | {run['n']} | {run['solved']} | {_pct(run['rate'])} | "
                     f"{_interval(run['wilson95'])} |")  # fmt: skip
    means = ", ".join(f"{k} {_number(v)}" for k, v in evaluation["means"].items())
    lines += ["", f"`{name}`: success {_pct(success['rate'])} {_interval(success['wilson95'])}; means over its "
              f"{unit}: {means}.", ""]  # fmt: skip
    paired = evaluation["paired"]
    if paired is not None:
        ref = paired["reference"]
        metrics = [f"{k} {_number(v['checkpoint'])} against {_number(v['reference'])}"
                   + ("" if v["ratio"] is None else f" (ratio {v['ratio']:.3f})")
                   for k, v in paired["both_solved"].items()]  # fmt: skip
        lines += [
            f"Paired with `{ref}` on the same {unit}: both solved {paired['both']}, only `{name}` "
            f"{paired['only_checkpoint']}, only `{ref}` {paired['only_reference']}, neither {paired['neither']}; "
            f"exact McNemar p = {paired['mcnemar_p']:.3g}. Over the {unit} both solved: {'; '.join(metrics)}.",
            "",
        ]
    recorded = evaluation["recorded"]
    columns = [c for c in recorded[0] if c != "unit"] if recorded else []
    lines += [
        f"The first {len(recorded)} {unit}, as recorded (`tests/agents/evaluation/test_checkpoints.py` measures them "
        "again):",
        "",
        "| unit | " + " | ".join(columns) + " |",
        "|---|" + "---:|" * len(columns),
        *("| " + " | ".join(str(r[k]) for k in ["unit", *columns]) + " |" for r in recorded),
        "",
    ]
    return lines
