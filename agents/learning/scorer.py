"""A learned candidate scorer for ReloPush-BOSS: a set model over the boxes of a search node (docs/design.md 6b).

The model reads the cheap per-box features of a node (:func:`planner.features.box_features`; every box of the
room is a token, delivered ones flagged) and the features of the candidates built there
(:func:`planner.features.candidate_features`), and has three heads:

* a **box head**: one logit per box still to deliver, trained with a listwise cross-entropy on the box the full
  planner realised at that node (which box's candidates to build first);
* a **candidate head**: one logit per built candidate, from the candidate's features and its box's embedding,
  trained on the candidate realised (which one to try first);
* a **cost-to-go head**: the pushing length from the node to the end of the plan (regression).

Boxes talk to each other through self-attention with padding masks, so the model is permutation-invariant and
takes rooms of any box count. :class:`LearnedScorer` adapts a trained model to the planner's
:class:`~planner.scoring.CandidateScorer` protocol (scores are negated logits: lower first). A model is saved as a
folder with ``scorer.pt`` (a ``state_dict``, loaded with ``weights_only=True``) and ``scorer.json`` (architecture,
feature normalisation, training settings, data and validation metrics). Training is deterministic for a seed.
"""

from __future__ import annotations

import io
import json
import math
import platform
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np

from agents.learning.policies import (
    KINDS,
    MAX_THREADS,
    ModelError,
    load_policy,
    model_digest,
    model_file,
    read_json,
    torch_module,
)
from agents.learning.policies import unreadable as unreadable_model
from planner.config import PlannerConfig, PtGraphConfig
from planner.features import BOX_FEATURES, CANDIDATE_FEATURES, candidate_features
from planner.pt_graph import Candidate
from planner.scoring import SearchNode
from planner.trace import SearchTrace, load_trace
from relopush_env.config import check_choice, check_fields, check_range, load_config
from relopush_env.errors import ConfigError, RelopushError
from relopush_env.files import atomic_write_bytes, atomic_write_text, check_output_folder, replaced_folder
from relopush_env.geometry import FloatArray
from relopush_env.render import save_curves_picture

#: File names of a saved model folder: record, weights (agents.learning.policies.KINDS), the validation nodes its
#: metrics were measured on.
META, WEIGHTS = KINDS["scorer"].files
VALIDATION = "validation.npz"
#: Every file of a model folder (:func:`train_scorer` replaces the folder as a whole).
FOLDER_FILES = (META, WEIGHTS, VALIDATION, "curve.png")
#: What needs torch, in the message when it is missing.
NEEDS_TORCH = "the learned scorer"
#: Version of the saved-model format.
MODEL_VERSION = 2


#: What may rank a node's boxes at planning time (:attr:`ScorerConfig.box_order`).
BOX_ORDERS = ("choice", "cost")
#: What the box and candidate heads learn (:attr:`ScorerConfig.target`).
TARGETS = ("first", "solution")


@dataclass(frozen=True)
class ScorerConfig:
    """Architecture and training settings of the scorer (``configs/train/scorer.yaml``).

    Attributes:
        seed: Seed of the initialisation, the validation split and the batch order.
        width: Embedding width.
        heads: Attention heads.
        layers: Self-attention layers.
        dropout: Dropout rate inside the attention layers and the heads during training.
        epochs: Passes over the training nodes.
        batch_size: Nodes per gradient step.
        learning_rate: Adam step size.
        weight_decay: AdamW weight decay.
        validation_fraction: Share of the trace files held out for validation (split by instance).
        nodes_per_trace: Most training nodes taken from one trace (a long backtracking search must not dominate).
        candidate_weight: Weight of the candidate head's loss.
        cost_weight: Weight of the cost-to-go loss (on the standardised target).
        box_cost_weight: Weight of the box-cost loss (each built box's cheapest candidate, standardised).
        box_order: What ranks the boxes at planning time: ``cost`` (the box-cost head, cheapest first) or
            ``choice`` (the box head's logits).
        target: What the heads learn: ``first`` (the planner's first choice at every node it tried one) or
            ``solution`` (at the nodes of the plans' paths only, the candidate whose subtree solved: where the
            search backtracked, the choice it came back to, not the one it tried first).
        threads: Torch CPU threads.
    """

    seed: int = 0
    width: int = 64
    heads: int = 4
    layers: int = 2
    dropout: float = 0.1
    epochs: int = 30
    batch_size: int = 64
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4
    validation_fraction: float = 0.2
    nodes_per_trace: int = 40
    candidate_weight: float = 1.0
    cost_weight: float = 0.2
    box_cost_weight: float = 1.0
    box_order: Literal["choice", "cost"] = "choice"
    target: Literal["first", "solution"] = "first"
    threads: int = 1

    def __post_init__(self) -> None:
        check_fields(self, "scorer", ("width", "heads", "layers", "epochs", "batch_size", "nodes_per_trace"), 1,
                     integer=True)  # fmt: skip
        check_range("scorer", "threads", self.threads, 1, MAX_THREADS, integer=True)
        check_range("scorer", "seed", self.seed, 0, integer=True)
        check_range("scorer", "learning_rate", self.learning_rate, 0.0, open_low=True)
        check_fields(self, "scorer", ("weight_decay", "candidate_weight", "cost_weight", "box_cost_weight"), 0.0)
        check_choice("scorer", "box_order", self.box_order, BOX_ORDERS)
        check_choice("scorer", "target", self.target, TARGETS)
        check_range("scorer", "validation_fraction", self.validation_fraction, 0.0, 1.0, open_high=True)
        check_range("scorer", "dropout", self.dropout, 0.0, 1.0, open_high=True)
        if self.width % self.heads:
            raise ConfigError(f"scorer: width ({self.width}) must be a multiple of heads ({self.heads})")


def load_scorer_config(name_or_path: str | Path = "scorer", **overrides: Any) -> ScorerConfig:
    """Load a :class:`ScorerConfig` from ``configs/train/<name>.yaml`` or a YAML file."""
    return load_config(ScorerConfig, "train", name_or_path, **overrides)


# --------------------------------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Example:
    """One training node: its features and what the planner realised there.

    Attributes:
        boxes: ``(n, len(BOX_FEATURES))`` box features.
        choosable: ``(n,)`` boxes still to deliver.
        candidates: ``(m, len(CANDIDATE_FEATURES))`` features of the candidates built.
        candidate_box: ``(m,)`` the box of each candidate.
        box_target: The box of the planner's first choice.
        candidate_target: The planner's first choice.
        cost_to_go: Pushing length from the node to the end of the plan, metres (NaN off the plan's path).
        box_cost: ``(n,)`` per box the cost of its cheapest candidate built at the node, metres (NaN for a box the
            search did not build there, or built without a candidate).
    """

    boxes: FloatArray
    choosable: np.ndarray
    candidates: FloatArray
    candidate_box: np.ndarray
    box_target: int
    candidate_target: int
    cost_to_go: float
    box_cost: FloatArray


def examples_of(trace: SearchTrace, cap: int | None = None, target: str = "first") -> list[Example]:
    """The training nodes of a trace: every node where the planner tried a candidate, and what it tried first.

    The target is the full planner's choice at the node: the candidate it tried first (cost order, after its
    conflict moves and promotions), realised or not; the cost-to-go is known on the plan's path only (NaN
    elsewhere). A trace that backtracked thousands of times would dominate the data, so at most ``cap`` nodes are
    kept per trace, the path's first. ``target="solution"``: only the nodes of the plan's path, each with the
    candidate whose subtree solved it.

    Args:
        trace: A search trace.
        cap: Largest number of nodes kept (``None``: all).
        target: ``first`` or ``solution`` (see :attr:`ScorerConfig.target`).
    """
    out = []
    nodes = sorted(trace.nodes, key=lambda n: (not n.solved, n.index))
    for node in nodes:
        if not node.tried or not node.candidates:
            continue
        first = node.tried[0][0] if target == "first" else node.realised
        if first is None:
            continue
        choosable = np.zeros(len(node.box_features), dtype=bool)
        choosable[list(node.boxes_left)] = True
        box_cost = np.full(len(node.box_features), np.nan)
        for c in node.candidates:
            box_cost[c.box] = np.fmin(box_cost[c.box], c.cost)
        out.append(
            Example(
                node.box_features,
                choosable,
                np.array([c.features for c in node.candidates], dtype=float),
                np.array([c.box for c in node.candidates], dtype=np.int64),
                node.candidates[first].box,
                first,
                node.cost_to_go,
                box_cost,
            )
        )
        if cap is not None and len(out) >= cap:
            break
    return out


def save_examples(path: Path, examples: Sequence[Example]) -> None:
    """Write examples to a compressed ``.npz`` (concatenated rows with offsets), atomically."""
    box_counts = np.array([len(e.boxes) for e in examples], dtype=np.int64)
    cand_counts = np.array([len(e.candidates) for e in examples], dtype=np.int64)
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer,
        box_counts=box_counts,
        cand_counts=cand_counts,
        boxes=np.concatenate([e.boxes for e in examples]),
        choosable=np.concatenate([e.choosable for e in examples]),
        candidates=np.concatenate([e.candidates for e in examples]),
        candidate_box=np.concatenate([e.candidate_box for e in examples]),
        targets=np.array([[e.box_target, e.candidate_target] for e in examples], dtype=np.int64),
        cost_to_go=np.array([e.cost_to_go for e in examples]),
        box_cost=np.concatenate([e.box_cost for e in examples]),
    )
    atomic_write_bytes(path, buffer.getvalue())


def load_examples(path: Path) -> list[Example]:
    """Read examples written by :func:`save_examples`."""
    with np.load(path) as d:
        b_end = np.cumsum(d["box_counts"])
        c_end = np.cumsum(d["cand_counts"])
        out = []
        for i, (targets, cost) in enumerate(zip(d["targets"], d["cost_to_go"], strict=True)):
            b = slice(int(b_end[i] - d["box_counts"][i]), int(b_end[i]))
            c = slice(int(c_end[i] - d["cand_counts"][i]), int(c_end[i]))
            out.append(
                Example(
                    d["boxes"][b],
                    d["choosable"][b],
                    d["candidates"][c],
                    d["candidate_box"][c],
                    int(targets[0]),
                    int(targets[1]),
                    float(cost),
                    d["box_cost"][b],
                )
            )
        return out


def read_traces(folder: str | Path, cap: int | None = None, target: str = "first") -> list[tuple[str, list[Example]]]:
    """Every trace file of a folder (``*.json``), as (instance, examples), sorted by file name.

    ``cap`` and ``target``: the most nodes per trace and what they are labelled with (see :func:`examples_of`).

    Raises:
        RelopushError: No trace file in the folder; a file that is not a trace of this version.
    """
    files = sorted(Path(folder).glob("*.json"))
    if not files:
        raise RelopushError(f"{folder}: no trace files (*.json); make them with 'relopush traces --out {folder}'")
    return [(t.instance, examples_of(t, cap, target)) for t in (load_trace(f) for f in files)]


@dataclass(frozen=True)
class _Stats:
    box_mean: list[float]
    box_std: list[float]
    cand_mean: list[float]
    cand_std: list[float]
    cost_mean: float
    cost_std: float
    box_cost_mean: float
    box_cost_std: float


def _finite_spread(values: FloatArray) -> tuple[float, float]:
    """Mean and spread of the finite values (0 and 1e-3 when there are none)."""
    v = values[np.isfinite(values)]
    return (float(v.mean()), float(max(v.std(), 1e-3))) if len(v) else (0.0, 1e-3)


def _stats(examples: Sequence[Example]) -> _Stats:
    boxes = np.concatenate([e.boxes for e in examples])
    cands = np.concatenate([e.candidates for e in examples])
    cost_mean, cost_std = _finite_spread(np.array([e.cost_to_go for e in examples]))
    box_cost_mean, box_cost_std = _finite_spread(np.concatenate([e.box_cost for e in examples]))

    def spread(a: FloatArray) -> list[float]:
        return [float(v) for v in np.maximum(a.std(axis=0), 1e-3)]

    return _Stats(
        [float(v) for v in boxes.mean(axis=0)], spread(boxes), [float(v) for v in cands.mean(axis=0)], spread(cands),
        cost_mean, cost_std, box_cost_mean, box_cost_std,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------------- model


def build_model(config: ScorerConfig, stats: _Stats) -> Any:
    """The torch module of the scorer (see the module docstring)."""
    torch = torch_module(NEEDS_TORCH)
    nn = torch.nn

    class SetScorer(nn.Module):  # type: ignore[misc,name-defined]
        def __init__(self) -> None:
            super().__init__()
            d = config.width
            self.register_buffer("box_mean", torch.tensor(stats.box_mean, dtype=torch.float32))
            self.register_buffer("box_std", torch.tensor(stats.box_std, dtype=torch.float32))
            self.register_buffer("cand_mean", torch.tensor(stats.cand_mean, dtype=torch.float32))
            self.register_buffer("cand_std", torch.tensor(stats.cand_std, dtype=torch.float32))
            p = config.dropout
            self.embed = nn.Sequential(nn.Linear(len(BOX_FEATURES), d), nn.ReLU(), nn.Dropout(p), nn.Linear(d, d))
            layer = nn.TransformerEncoderLayer(d, config.heads, 2 * d, dropout=p, batch_first=True, norm_first=True)
            self.encoder = nn.TransformerEncoder(layer, config.layers, enable_nested_tensor=False)
            self.box_head = nn.Sequential(nn.LayerNorm(d), nn.Dropout(p), nn.Linear(d, 1))
            self.cand_head = nn.Sequential(
                nn.Linear(len(CANDIDATE_FEATURES) + d, d), nn.ReLU(), nn.Dropout(p), nn.Linear(d, 1)
            )
            self.cost_head = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, d), nn.ReLU(), nn.Dropout(p), nn.Linear(d, 1))
            self.box_cost_head = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, d), nn.ReLU(), nn.Linear(d, 1))

        def encode(self, boxes: Any, valid: Any) -> Any:
            x = self.embed((boxes - self.box_mean) / self.box_std)
            return self.encoder(x, src_key_padding_mask=~valid)

        def forward(self, boxes: Any, valid: Any, cands: Any, cand_box: Any) -> tuple[Any, Any, Any, Any]:
            h = self.encode(boxes, valid)
            box_logits = self.box_head(h).squeeze(-1)
            box_cost = self.box_cost_head(h).squeeze(-1)
            owner = torch.gather(h, 1, cand_box.clamp(min=0)[..., None].expand(-1, -1, h.shape[-1]))
            c = torch.cat([(cands - self.cand_mean) / self.cand_std, owner], dim=-1)
            cand_logits = self.cand_head(c).squeeze(-1)
            w = valid.to(h.dtype)[..., None]
            pooled = (h * w).sum(1) / w.sum(1).clamp(min=1.0)
            return box_logits, cand_logits, self.cost_head(pooled).squeeze(-1), box_cost

    return SetScorer()


def _batch(examples: Sequence[Example]) -> dict[str, Any]:
    """Padded tensors of a batch of nodes."""
    torch = torch_module(NEEDS_TORCH)
    n = max(len(e.boxes) for e in examples)
    m = max(len(e.candidates) for e in examples)
    B = len(examples)
    boxes = np.zeros((B, n, len(BOX_FEATURES)), dtype=np.float32)
    valid = np.zeros((B, n), dtype=bool)
    choosable = np.zeros((B, n), dtype=bool)
    cands = np.zeros((B, m, len(CANDIDATE_FEATURES)), dtype=np.float32)
    cand_box = np.zeros((B, m), dtype=np.int64)
    cand_valid = np.zeros((B, m), dtype=bool)
    box_cost = np.full((B, n), np.nan, dtype=np.float32)
    for i, e in enumerate(examples):
        boxes[i, : len(e.boxes)] = e.boxes
        valid[i, : len(e.boxes)] = True
        choosable[i, : len(e.boxes)] = e.choosable
        cands[i, : len(e.candidates)] = e.candidates
        cand_box[i, : len(e.candidates)] = e.candidate_box
        cand_valid[i, : len(e.candidates)] = True
        box_cost[i, : len(e.boxes)] = e.box_cost
    return {
        "boxes": torch.from_numpy(boxes),
        "valid": torch.from_numpy(valid),
        "choosable": torch.from_numpy(choosable),
        "cands": torch.from_numpy(cands),
        "cand_box": torch.from_numpy(cand_box),
        "cand_valid": torch.from_numpy(cand_valid),
        "box_target": torch.tensor([e.box_target for e in examples]),
        "cand_target": torch.tensor([e.candidate_target for e in examples]),
        "cost": torch.tensor([e.cost_to_go for e in examples], dtype=torch.float32),
        "box_cost": torch.from_numpy(box_cost),
    }


def _masked(logits: Any, mask: Any) -> Any:
    return logits.masked_fill(~mask, -1e9)


def box_keys(box_logits: Any, box_cost: Any, order: str) -> Any:
    """The planning-time order of boxes as keys, lower first: the predicted cost, or the negated choice logit."""
    return box_cost if order == "cost" else -box_logits


# --------------------------------------------------------------------------------------------------- training


@dataclass(frozen=True)
class Metrics:
    """Validation figures of a scorer.

    Attributes:
        nodes: Validation nodes.
        box_top1: Share of nodes where the box ranked first is the box of the planner's first choice.
        box_top3: The same within the first three.
        candidate_top1: Share of nodes where the candidate ranked first is the planner's first choice.
        cost_mae_m: Mean absolute error of the cost-to-go on the nodes of the plans' paths, metres.
        first_choice_top1: The same agreement for the cheapest candidate's box, for comparison (below 1 where
            the planner's conflict moves or promotions put another first).
        prerelocation_top1: Among the nodes whose first choice is a box that needs a prerelocation, the share
            where it is the one ranked first among the boxes that need one: the box ``lazy: learned`` with
            ``learned_top_k: 1`` builds beside the boxes that need none (the others' first choices it always has).
        box_cost_mae_m: Mean absolute error of the box-cost head on the boxes built at the nodes, metres.
    """

    nodes: int
    box_top1: float
    box_top3: float
    candidate_top1: float
    cost_mae_m: float
    first_choice_top1: float
    prerelocation_top1: float
    box_cost_mae_m: float


def evaluate_model(model: Any, examples: Sequence[Example], stats: _Stats, order: str) -> Metrics:
    """Agreement of a model with the planner's choices on some nodes, its boxes ranked by ``order``."""
    torch = torch_module(NEEDS_TORCH)
    if not examples:
        return Metrics(0, *[math.nan] * 7)
    model.eval()
    needs_col = BOX_FEATURES.index("needs_prerelocation")
    top1 = top3 = cand1 = cheapest = n_cost = n_box_cost = expensive = expensive_hit = 0
    err = box_err = 0.0
    with torch.no_grad():
        for lo in range(0, len(examples), 256):
            part = examples[lo : lo + 256]
            b = _batch(part)
            box_logits, cand_logits, cost, box_cost = model(b["boxes"], b["valid"], b["cands"], b["cand_box"])
            keys = box_keys(box_logits, box_cost, order).masked_fill(~b["choosable"], math.inf)
            ranked = torch.argsort(keys, dim=1, stable=True)
            target = b["box_target"][:, None]
            top1 += int((ranked[:, :1] == target).any(1).sum())
            top3 += int((ranked[:, :3] == target).any(1).sum())
            best_cand = _masked(cand_logits, b["cand_valid"]).argmax(1)
            cand1 += int((best_cand == b["cand_target"]).sum())
            known = torch.isfinite(b["cost"])
            err += float((cost * stats.cost_std + stats.cost_mean - b["cost"])[known].abs().sum())
            n_cost += int(known.sum())
            built = torch.isfinite(b["box_cost"])
            box_err += float((box_cost * stats.box_cost_std + stats.box_cost_mean - b["box_cost"])[built].abs().sum())
            n_box_cost += int(built.sum())
            needs = b["boxes"][..., needs_col] > 0.5
            first_needing = keys.masked_fill(~needs, math.inf).argmin(1)
            for i, e in enumerate(part):
                cheapest += int(e.candidate_box[int(np.argmin(e.candidates[:, 0]))] == e.box_target)
                if bool(needs[i, e.box_target]):
                    expensive += 1
                    expensive_hit += int(first_needing[i]) == e.box_target
    n = len(examples)
    return Metrics(
        n,
        top1 / n,
        top3 / n,
        cand1 / n,
        err / n_cost if n_cost else math.nan,
        cheapest / n,
        expensive_hit / expensive if expensive else math.nan,
        box_err / n_box_cost if n_box_cost else math.nan,
    )


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train_scorer` wrote and measured.

    Attributes:
        out_dir: The model folder.
        metrics: Validation metrics of the final model.
        curve: Per epoch: (epoch, training loss, validation box top-1).
        n_train: Training nodes.
        n_validation: Validation nodes.
    """

    out_dir: Path
    metrics: Metrics
    curve: tuple[tuple[int, float, float], ...]
    n_train: int
    n_validation: int


def _split(instances: Sequence[tuple[str, list[Example]]], fraction: float, seed: int) -> tuple[list[Example], ...]:
    """Split by instance (a node and its parent never fall on both sides)."""
    order = np.random.default_rng(seed).permutation(len(instances))
    n_val = round(fraction * len(instances))
    if fraction > 0.0 and len(instances) > 1:
        n_val = min(max(n_val, 1), len(instances) - 1)
    val = {int(i) for i in order[:n_val]}
    train = [e for i, (_, ex) in enumerate(instances) if i not in val for e in ex]
    valid = [e for i, (_, ex) in enumerate(instances) if i in val for e in ex]
    return train, valid


def train_scorer(
    traces: str | Path,
    out_dir: str | Path,
    config: ScorerConfig | None = None,
    progress: Any = None,
    command: str = "",
) -> TrainResult:
    """Train a scorer on a folder of traces and save it (with its curve picture and metrics).

    Args:
        traces: A folder of trace files (``relopush traces --out``).
        out_dir: The model folder to write (``scorer.pt``, ``scorer.json``, ``validation.npz``, ``curve.png``),
            checked before the training and replaced as a whole after it.
        config: Settings (default: ``configs/train/scorer.yaml``).
        progress: Called after each epoch with (epoch, epochs, training loss, validation box top-1).
        command: The command that made the model, recorded in ``scorer.json``.

    Raises:
        RelopushError: No usable traces, or an output folder that cannot be replaced (before the training).
    """
    torch = torch_module(NEEDS_TORCH)
    cfg = config or load_scorer_config()
    out = check_output_folder(out_dir, FOLDER_FILES)
    instances = read_traces(traces, cfg.nodes_per_trace, cfg.target)
    train, valid = _split(instances, cfg.validation_fraction, cfg.seed)
    if not train:
        raise RelopushError(f"{traces}: no solved node to train on (the traces hold no successful plan)")
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    deterministic = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        return _train(torch, cfg, instances, train, valid, out, traces, progress, command)
    finally:
        torch.use_deterministic_algorithms(deterministic)


def _train(
    torch: Any,
    cfg: ScorerConfig,
    instances: Sequence[tuple[str, list[Example]]],
    train: list[Example],
    valid: list[Example],
    out: Path,
    traces: str | Path,
    progress: Any,
    command: str,
) -> TrainResult:
    stats = _stats(train)
    model = build_model(cfg, stats)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay)
    rng = np.random.default_rng(cfg.seed)
    ce = torch.nn.functional.cross_entropy
    curve: list[tuple[int, float, float]] = []
    for epoch in range(1, cfg.epochs + 1):
        model.train()
        order = rng.permutation(len(train))
        total = 0.0
        for lo in range(0, len(order), cfg.batch_size):
            b = _batch([train[int(i)] for i in order[lo : lo + cfg.batch_size]])
            box_logits, cand_logits, cost, box_cost = model(b["boxes"], b["valid"], b["cands"], b["cand_box"])
            loss = ce(_masked(box_logits, b["choosable"]), b["box_target"])
            built = torch.isfinite(b["box_cost"])
            if bool(built.any()):
                target = (b["box_cost"][built] - stats.box_cost_mean) / stats.box_cost_std
                loss = loss + cfg.box_cost_weight * torch.nn.functional.mse_loss(box_cost[built], target)
            loss = loss + cfg.candidate_weight * ce(_masked(cand_logits, b["cand_valid"]), b["cand_target"])
            known = torch.isfinite(b["cost"])
            if bool(known.any()):
                target = (b["cost"][known] - stats.cost_mean) / stats.cost_std
                loss = loss + cfg.cost_weight * torch.nn.functional.mse_loss(cost[known], target)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(b["cost"])
        metrics = evaluate_model(model, valid or train, stats, cfg.box_order)
        curve.append((epoch, total / len(train), metrics.box_top1))
        if progress is not None:
            progress(epoch, cfg.epochs, total / len(train), metrics.box_top1)
    metrics = evaluate_model(model, valid or train, stats, cfg.box_order)
    meta = {
        "version": MODEL_VERSION,
        "config": asdict(cfg),
        "stats": asdict(stats),
        "box_features": list(BOX_FEATURES),
        "candidate_features": list(CANDIDATE_FEATURES),
        "data": {
            "traces": str(traces),
            "instances": [name for name, _ in instances],
            "train_nodes": len(train),
            "validation_nodes": len(valid),
        },
        "metrics": asdict(metrics),
        "curve": curve,
        "command": command,
        "torch": str(torch.__version__),
        "python": platform.python_version(),
    }
    buffer = io.BytesIO()
    torch.save(model.state_dict(), buffer)
    epochs = [c[0] for c in curve]
    with replaced_folder(out, FOLDER_FILES) as folder:
        atomic_write_bytes(folder / WEIGHTS, buffer.getvalue())
        if valid:
            save_examples(folder / VALIDATION, valid)
        atomic_write_text(folder / META, json.dumps(meta, indent=1) + "\n")
        save_curves_picture(
            {"training loss": (epochs, [c[1] for c in curve]), "validation box top-1": (epochs, [c[2] for c in curve])},
            folder / "curve.png",
            "epoch",
            title=f"scorer: {len(train)} training nodes, {len(valid)} validation nodes",
        )
    return TrainResult(out, metrics, tuple(curve), len(train), len(valid))


# --------------------------------------------------------------------------------------------------- use


def default_model_dir() -> Path:
    """The model shipped with the package (``agents/data/scorer``)."""
    return Path(str(resources.files("agents").joinpath("data", "scorer")))


#: The other models shipped with the package, by the name ``--scorer`` takes: their folders under ``agents/data``.
SHIPPED_SCORERS = {"dense": "scorer-dense"}


def shipped_scorer_dir(name: str) -> Path | None:
    """The folder of a shipped model named ``name`` (:data:`SHIPPED_SCORERS`), else ``None``."""
    folder = SHIPPED_SCORERS.get(name)
    return None if folder is None else Path(str(resources.files("agents").joinpath("data", folder)))


@dataclass(frozen=True, eq=False)
class SavedModel:
    """A loaded model folder.

    Attributes:
        path: The folder.
        model: The torch module (evaluation mode).
        meta: The contents of ``scorer.json``.
    """

    path: Path
    model: Any
    meta: dict[str, Any]

    @property
    def metrics(self) -> Metrics:
        """The validation metrics recorded when the model was trained."""
        return Metrics(**self.meta["metrics"])

    def evaluate_validation(self) -> Metrics:
        """The metrics measured again on the validation nodes saved with the model (they must equal the record).

        Raises:
            RelopushError: The model was saved without validation nodes.
        """
        path = self.path / VALIDATION
        if not path.is_file():
            raise RelopushError(f"{self.path}: no {VALIDATION} (trained without a validation split)")
        stats = _Stats(**self.meta["stats"])
        return evaluate_model(self.model, load_examples(path), stats, self.meta["config"]["box_order"])


def load_model(path: str | Path | None = None) -> SavedModel:
    """Read a model folder (default: the shipped model); weights are read with ``weights_only=True``.

    :func:`agents.learning.policies.load_policy` (kind ``scorer``) makes the planner's scorer of one.

    Raises:
        ModelError: Missing or unreadable files, another format version, or features that differ from this
            featuriser's.
    """
    torch = torch_module(NEEDS_TORCH)
    folder = model_file("scorer", path if path is not None else default_model_dir())
    meta_file, weights = folder / META, folder / WEIGHTS
    meta = read_json("scorer", meta_file)
    if meta.get("version") != MODEL_VERSION:
        raise ModelError(f"{meta_file}: version: expected {MODEL_VERSION}, got {meta.get('version')!r}")
    if tuple(meta.get("box_features", ())) != BOX_FEATURES or tuple(meta.get("candidate_features", ())) != (
        CANDIDATE_FEATURES
    ):
        raise ModelError(f"{meta_file}: trained on other features than this featuriser's; train it again")
    try:
        config = ScorerConfig(**meta["config"])
        model = build_model(config, _Stats(**meta["stats"]))
    except KeyError as exc:
        raise unreadable_model("scorer", meta_file, f"no {exc}") from None
    except (TypeError, ValueError, RuntimeError, ConfigError) as exc:
        raise unreadable_model("scorer", meta_file, exc) from None
    try:
        state = torch.load(weights, weights_only=True)
    except Exception as exc:  # torch's unpickler raises what the bytes happen to trigger (IndexError, KeyError, ...)
        raise unreadable_model("scorer", weights, f"not torch weights ({type(exc).__name__}: {exc})") from None
    try:
        model.load_state_dict(state)
    except (RuntimeError, TypeError, AttributeError) as exc:
        first = next((line.strip() for line in str(exc).splitlines()[1:] if line.strip()), str(exc))
        raise unreadable_model(
            "scorer", weights, f"weights of another architecture than {META} describes ({first})"
        ) from None
    model.eval()
    # The settings as the model was built, defaults filled in (a record written without box_order has its default).
    return SavedModel(folder, model, {**meta, "config": asdict(config)})


class LearnedScorer:
    """A trained model as the planner's :class:`~planner.scoring.CandidateScorer` (lower scores first).

    The box embeddings of a node are computed once, when its boxes are scored, and reused for its candidates.
    """

    def __init__(self, saved: SavedModel) -> None:
        """Wrap a loaded model."""
        self.saved = saved
        self._torch = torch_module(NEEDS_TORCH)
        self._order = str(saved.meta["config"]["box_order"])
        self._node: tuple[object, Any] | None = None

    def _encoded(self, node: SearchNode) -> Any:
        if self._node is not None and self._node[0] is node.state:
            return self._node[1]
        torch = self._torch
        boxes = torch.from_numpy(node.features.values.astype(np.float32))[None]
        valid = torch.ones(boxes.shape[:2], dtype=torch.bool)
        with torch.no_grad():
            h = self.saved.model.encode(boxes, valid)
        self._node = (node.state, h)
        return h

    def score_boxes(self, node: SearchNode) -> FloatArray:
        """Keys of ``node.boxes_left`` in the model's box order (predicted costs, or negated choice logits)."""
        model = self.saved.model
        h = self._encoded(node)
        with self._torch.no_grad():
            keys = box_keys(model.box_head(h).squeeze(-1)[0], model.box_cost_head(h).squeeze(-1)[0], self._order)
        return np.asarray(keys.numpy().astype(float)[list(node.boxes_left)], dtype=float)

    def score_candidates(self, node: SearchNode, candidates: Sequence[Candidate]) -> FloatArray:
        """Negated candidate logits, the features taken among every candidate built at the node."""
        torch = self._torch
        model = self.saved.model
        built = list(node.candidates)
        rows = candidate_features(built)
        index = [next(i for i, c in enumerate(built) if c is cand) for cand in candidates]
        h = self._encoded(node)
        with torch.no_grad():
            feats = torch.from_numpy(rows[index].astype(np.float32))[None]
            owner = h[0, [c.box for c in candidates]][None]
            c = torch.cat([(feats - model.cand_mean) / model.cand_std, owner], dim=-1)
            logits = model.cand_head(c).squeeze(-1)[0]
        return np.asarray(-logits.numpy().astype(float), dtype=float)


def checked_scorer(configs: Sequence[PlannerConfig], path: str | None = None) -> str:
    """Check, before any planning, the learned scorer of the ``lazy: learned`` planners among ``configs``.

    The scorer is loaded once (a corrupt one fails here, in one line, not in every task) and its digest is what the
    result tables key the planners' rows by, beside their configurations (its content: another model under the same
    path is another input).

    Returns:
        The digest of the scorer's files (:func:`agents.learning.policies.model_digest`), or ``""`` when no planner
        uses a scorer.

    Raises:
        ModelError: The scorer cannot be loaded.
        RelopushError: ``path`` given while no planner uses a scorer (it would be ignored), or torch is missing.
    """
    learned = [c for c in configs if isinstance(c, PtGraphConfig) and c.needs_scorer]
    if not learned:
        if path is not None:
            names = ", ".join(c.name for c in configs)
            raise RelopushError(
                f"--scorer {path}: not used by {names} (a learned scorer orders the search of lazy: learned planners, "
                "such as boss-learned)"
            )
        return ""
    load_policy("scorer", path)
    return model_digest("scorer", path)


def scorer_for(config: PlannerConfig, path: str | None = None) -> LearnedScorer | None:
    """The scorer of a ``lazy: learned`` planner (the model folder ``path``, default the shipped one), else None.

    The scorer is :func:`agents.learning.policies.load_policy` of kind ``scorer`` (one per folder and process).

    Raises:
        ModelError: The model folder cannot be loaded.
        RelopushError: Torch is missing.
    """
    if not (isinstance(config, PtGraphConfig) and config.needs_scorer):
        return None
    scorer: LearnedScorer = load_policy("scorer", path)
    return scorer
