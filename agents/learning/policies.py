"""Trained policies and models, loaded by kind and path with one error format (docs/design.md 6b).

The kinds (:data:`KINDS`) and what :func:`load_policy` returns for each:

* ``sac``: an SB3 SAC + HER model (``model.zip`` of ``relopush train-sac`` or ``relopush train-bc``, or the folder
  holding it), with the environment it is given (HER relabels goals through the environment);
* ``bc``: the SAC model of a behaviour-cloning folder (``model.zip`` and ``bc.json``, which names its environment);
* ``maskable-ppo``: a MaskablePPO model of ``relopush train-rearrange`` (``model.zip`` or the folder holding it);
* ``scorer``: a learned scorer folder (``scorer.json`` and ``scorer.pt``; none: the model shipped in the package) as
  the planner's :class:`~agents.learning.scorer.LearnedScorer`, one per folder and process.

A ``sac``, ``bc`` or ``maskable-ppo`` path may also be a checkpoint (:mod:`agents.learning.checkpoints`): a folder
of ``checkpoint.json`` and ``policy.pt``, or the name of one shipped in the package (``sac-her-pushone``, a string
without a slash), loaded into a fresh model of its recorded architecture.

Every failure is one line. A missing model is ``PATH: no <model> (expected FILES; COMMAND)`` and a corrupt one
``FILE: unreadable <model>: REASON``, both :class:`ModelError`; a missing optional package is ``<what> needs the
'rl' extra (pip install 'relopush[rl]'): REASON`` (:func:`require_extra`, a :class:`RelopushError`). Torch,
stable-baselines3 and sb3-contrib are imported when a model is loaded, never when this module is.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import pickle
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, Literal

from relopush_env.errors import RelopushError

PolicyKind = Literal["sac", "bc", "maskable-ppo", "scorer"]


@dataclass(frozen=True)
class ModelFormat:
    """What a kind of model is saved as.

    Attributes:
        what: The model's name in messages.
        files: The files of a model folder; a path may also name the only one directly (``model.zip``).
        made_by: The command that writes one.
    """

    what: str
    files: tuple[str, ...]
    made_by: str


#: The kinds of model :func:`load_policy` loads.
KINDS: dict[PolicyKind, ModelFormat] = {
    "sac": ModelFormat("SAC + HER model", ("model.zip",), "relopush train-sac --out or relopush train-bc --out"),
    "bc": ModelFormat("behaviour-cloning model", ("model.zip", "bc.json"), "relopush train-bc --out"),
    "maskable-ppo": ModelFormat("MaskablePPO model", ("model.zip",), "relopush train-rearrange --out"),
    "scorer": ModelFormat("learned scorer", ("scorer.json", "scorer.pt"), "relopush train-scorer --out"),
}

#: What loading a model that is not one raises (torch, zip files, pickles and SB3's own checks).
CORRUPT = (OSError, ValueError, KeyError, AssertionError, RuntimeError, EOFError, zipfile.BadZipFile,
           pickle.UnpicklingError)  # fmt: skip


class ModelError(RelopushError):
    """A trained model that is missing or cannot be read (its path and what was expected, in one line)."""


def require_extra(what: str, module: str) -> Any:
    """Import a package of the ``rl`` extra (torch, stable_baselines3, sb3_contrib).

    Args:
        what: What needs it, the start of the message (``the learned scorer``).
        module: The module to import.

    Raises:
        RelopushError: ``<what> needs the 'rl' extra (pip install 'relopush[rl]'): REASON``.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise RelopushError(f"{what} needs the 'rl' extra (pip install 'relopush[rl]'): {exc}") from None


#: The most torch CPU threads a training configuration may ask for (each thread takes its own stack and buffers:
#: 100000 ran out of memory or crashed the process).
MAX_THREADS = 256


def torch_module(what: str) -> Any:
    """The ``torch`` module (:func:`require_extra`)."""
    return require_extra(what, "torch")


def model_file(kind: PolicyKind, path: str | Path) -> Path:
    """Where a model of a kind is: ``model.zip`` (``path`` or inside the folder ``path``) or the model folder.

    Only checks that the files exist; nothing heavy is imported.

    Raises:
        ModelError: A file of the model is missing.
    """
    form = KINDS[kind]
    if kind != "scorer":
        from agents.learning.checkpoints import checkpoint_folder

        folder = checkpoint_folder(kind, path)
        if folder is not None:
            return folder
    p = Path(path)
    if kind == "scorer" and not p.exists():
        from agents.learning.scorer import shipped_scorer_dir

        p = shipped_scorer_dir(str(path)) or p
    if len(form.files) == 1:
        file = p / form.files[0] if p.is_dir() else p
        if file.is_file():
            return file
    elif all((p / name).is_file() for name in form.files):
        return p
    if kind == "scorer":
        from agents.learning.scorer import SHIPPED_SCORERS

        raise ModelError(f"{path}: no {form.what} (expected {' and '.join(form.files)}; {form.made_by}; or a shipped"
                         f" scorer's name: {', '.join(SHIPPED_SCORERS)})")  # fmt: skip
    from agents.learning.checkpoints import shipped_names

    shipped = ", ".join(shipped_names()) or "none"
    raise ModelError(f"{path}: no {form.what} (expected {' and '.join(form.files)}; {form.made_by}; or a checkpoint:"
                     f" a folder of checkpoint.json and policy.pt, or a shipped name: {shipped})")  # fmt: skip


def unreadable(kind: PolicyKind, file: str | Path, exc: BaseException | str) -> ModelError:
    """The error of a model file that exists but cannot be read (one line, however long the reason)."""
    reason = " ".join(str(exc).split())
    if len(reason) > 300:
        reason = reason[:297] + "..."
    return ModelError(f"{file}: unreadable {KINDS[kind].what}: {reason}")


def model_digest(kind: PolicyKind, path: str | Path | None = None) -> str:
    """A short hash of a model's files (their bytes): the identity of a model in result tables.

    ``path`` as for :func:`load_policy` (``scorer``: ``None`` for the shipped model). A model of one file is the hash
    of its bytes; a folder the hash of its files' names and bytes; a checkpoint the hash of its weights and its
    ``model`` record (:func:`agents.learning.checkpoints.checkpoint_digest`).

    Raises:
        ModelError: A file of the model is missing or cannot be read.
    """
    if path is None and kind == "scorer":
        from agents.learning.scorer import default_model_dir

        path = default_model_dir()
    if path is None:
        raise ModelError(f"no path of a {KINDS[kind].what} given")
    found = model_file(kind, path)
    if kind != "scorer":
        from agents.learning.checkpoints import checkpoint_digest, is_checkpoint

        if is_checkpoint(path):
            return checkpoint_digest(found)
    digest = hashlib.sha256()
    try:
        if found.is_file():
            digest.update(found.read_bytes())
        else:
            for name in KINDS[kind].files:
                digest.update(name.encode() + b"\0" + (found / name).read_bytes())
    except OSError as exc:
        raise unreadable(kind, found, exc.strerror or exc) from None
    return digest.hexdigest()[:16]


def read_json(kind: PolicyKind, file: Path) -> dict[str, Any]:
    """A JSON object of a model folder (``bc.json``, ``scorer.json``).

    Raises:
        ModelError: The file is unreadable, not JSON, or not an object.
    """
    try:
        value = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise unreadable(kind, file, exc) from None
    if not isinstance(value, dict):
        raise unreadable(kind, file, ValueError(f"expected a JSON object, got {type(value).__name__}"))
    return value


def _sb3_load(kind: PolicyKind, file: Path, load: Callable[..., Any], **kwargs: Any) -> Any:
    try:
        return load(str(file), device="cpu", **kwargs)
    except CORRUPT as exc:
        raise unreadable(kind, file, exc) from None


def _sac(kind: PolicyKind, file: Path, env_id: str, env_kwargs: Mapping[str, Any]) -> Any:
    sb3 = require_extra("reinforcement learning", "stable_baselines3")
    import gymnasium as gym

    import relopush_env  # noqa: F401  (registers the environments)

    return _sb3_load(kind, file, sb3.SAC.load, env=gym.make(env_id, **dict(env_kwargs)))


@cache
def _learned_scorer(path: str | None) -> Any:
    from agents.learning.scorer import LearnedScorer, load_model

    torch_module("the learned scorer").set_num_threads(1)
    return LearnedScorer(load_model(path))


#: The environment of a ``sac`` model.zip unless told otherwise.
DEFAULT_ENV = "relopush/PushOne-v0"


def load_policy(
    kind: PolicyKind,
    path: str | Path | None = None,
    env_id: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> Any:
    """Load a trained model of a kind (module docstring) from its path.

    Args:
        kind: ``sac``, ``bc``, ``maskable-ppo`` or ``scorer``.
        path: The model file or folder, or a shipped checkpoint's name (``scorer``: ``None`` for the shipped model).
        env_id: The environment of a ``sac`` model.zip (``None``: :data:`DEFAULT_ENV`; a ``bc`` folder names its
            own); a checkpoint records its own and refuses another.
        env_kwargs: Its ``gymnasium.make`` keyword arguments.

    Returns:
        An SB3 ``SAC`` (``sac``, ``bc``), an sb3-contrib ``MaskablePPO`` or a ``LearnedScorer`` (cached per path).

    Raises:
        ModelError: The model is missing or unreadable.
        RelopushError: The ``rl`` extra is not installed.
    """
    if kind == "scorer":
        return _learned_scorer(None if path is None else str(path))
    if path is None:
        raise ModelError(f"no path of a {KINDS[kind].what} given")
    from agents.learning.checkpoints import checkpoint_folder, load_checkpoint

    folder = checkpoint_folder(kind, path)
    if folder is not None:
        return load_checkpoint(folder, kind, env_id, env_kwargs)
    if kind == "sac":
        return _sac(kind, model_file(kind, path), env_id or DEFAULT_ENV, env_kwargs or {})
    if kind == "bc":
        folder = model_file(kind, path)
        meta = read_json(kind, folder / "bc.json")
        if not isinstance(meta.get("env_id"), str) or not isinstance(meta.get("env_kwargs"), dict):
            raise unreadable(kind, folder / "bc.json", ValueError("no env_id and env_kwargs"))
        return _sac(kind, folder / "model.zip", meta["env_id"], meta["env_kwargs"])
    require_extra("MaskablePPO", "torch")
    contrib = require_extra("MaskablePPO", "sb3_contrib")
    return _sb3_load(kind, model_file(kind, path), contrib.MaskablePPO.load)
