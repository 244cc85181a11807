"""Goal vectors of the push environments and the vectorised goal tests and rewards on them.

A goal vector holds ``max_boxes`` slots of :data:`SLOT` values each: ``x, y`` (m, world frame),
``cos(k theta), sin(k theta)`` and ``k``, where ``k`` is the symmetry order of the box (4 for a square, whose pose
repeats every pi/2; 2 for a rectangle, every pi). The encoding is continuous and identical for poses that differ by
a symmetry of the box (DESIGN section 2). Slots beyond the scenario's boxes are all zeros in both the achieved and
the desired goal, so they match trivially and ``k == 0`` marks them as padding: every function here works from the
two goal arrays alone, as hindsight relabelling needs (only the failure penalty also reads the steps' infos).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.errors import EnvArgumentError
from relopush_env.geometry import FloatArray

#: Values per box slot: x, y, cos(k theta), sin(k theta), k.
SLOT = 5


def symmetry_order(symmetry: ArrayLike) -> FloatArray:
    """Symmetry order ``k = 2 pi / symmetry`` (4 for pi/2, 2 for pi)."""
    return np.asarray(np.rint(2.0 * math.pi / np.asarray(symmetry, dtype=float)))


def encode_goals(poses: ArrayLike, symmetry: ArrayLike, max_boxes: int) -> FloatArray:
    """Goal vector ``(max_boxes * SLOT,)`` of box poses ``(n, 3)`` with per-box symmetries (rad), zero-padded.

    Raises:
        ValueError: More boxes than ``max_boxes``.
    """
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    n = len(p)
    if n > max_boxes:
        raise ValueError(f"{n} boxes do not fit in max_boxes={max_boxes}")
    k = np.broadcast_to(symmetry_order(symmetry), (n,))
    out = np.zeros((max_boxes, SLOT))
    out[:n, 0] = p[:, 0]
    out[:n, 1] = p[:, 1]
    out[:n, 2] = np.cos(k * p[:, 2])
    out[:n, 3] = np.sin(k * p[:, 2])
    out[:n, 4] = k
    return out.reshape(-1)


def goal_errors(achieved_goal: ArrayLike, desired_goal: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-slot position and orientation errors between goal vectors ``(..., max_boxes * SLOT)``.

    Returns:
        ``(dxy, dyaw, real)``, each ``(..., max_boxes)``: centre distance (m), orientation error modulo the box
        symmetry (rad, in ``[0, pi / k]``), and 1.0 for real boxes, 0.0 for padding.
    """
    a = np.asarray(achieved_goal, dtype=float)
    d = np.asarray(desired_goal, dtype=float)
    a = a.reshape(*a.shape[:-1], -1, SLOT)
    d = d.reshape(*d.shape[:-1], -1, SLOT)
    dxy = np.hypot(a[..., 0] - d[..., 0], a[..., 1] - d[..., 1])
    # Angle between the encoded directions (k * theta) is k times the yaw error modulo the symmetry.
    cross = a[..., 3] * d[..., 2] - a[..., 2] * d[..., 3]
    dot = a[..., 2] * d[..., 2] + a[..., 3] * d[..., 3]
    k = d[..., 4]
    real = (k > 0.0).astype(float)
    dyaw = np.abs(np.arctan2(cross, dot)) / np.where(k > 0.0, k, 1.0)
    return dxy, dyaw * real, real


def slots_at_goal(
    achieved_goal: ArrayLike, desired_goal: ArrayLike, tol_xy: float, tol_yaw: float | None
) -> FloatArray:
    """Per slot 1.0 where the box is at its goal (padding always is), ``(..., max_boxes)``.

    Args:
        achieved_goal: Goal vectors of the box poses.
        desired_goal: Goal vectors of the goals.
        tol_xy: Centre tolerance, m.
        tol_yaw: Orientation tolerance modulo the symmetry, rad; ``None`` ignores orientation.
    """
    return at_goal_flags(goal_errors(achieved_goal, desired_goal), tol_xy, tol_yaw)


def at_goal_flags(
    errors: tuple[FloatArray, FloatArray, FloatArray], tol_xy: float, tol_yaw: float | None
) -> FloatArray:
    """:func:`slots_at_goal` from the :func:`goal_errors` of the goal vectors."""
    dxy, dyaw, _ = errors
    ok = dxy <= tol_xy
    if tol_yaw is not None:
        ok &= dyaw <= tol_yaw
    return ok.astype(float)


def failure_flags(info: Any, batch_shape: tuple[int, ...], required: bool = False) -> FloatArray:
    """The ``failure`` entries of ``info`` as floats of ``batch_shape``.

    ``info`` is what :meth:`compute_reward` receives: one info mapping, a mapping of arrays (vector envs), or a
    sequence / object array of mappings (Stable-Baselines3's replay buffer).

    Args:
        info: The infos.
        batch_shape: Shape of the rewards.
        required: Whether every info must hold ``failure`` (else a missing one counts as no failure).

    Raises:
        EnvArgumentError: With ``required``, an info without ``failure`` (an empty mapping, say), or a batch of
            infos of another size.
    """
    if isinstance(info, Mapping):
        if "failure" not in info:
            if required:
                raise EnvArgumentError(_MISSING_FAILURE.format(f"got an info with keys {sorted(info)}"))
            return np.zeros(batch_shape)
        value = np.asarray(info["failure"], dtype=float)
        try:
            return np.broadcast_to(value, batch_shape).astype(float)
        except ValueError:
            raise EnvArgumentError(
                f"compute_reward: info['failure'] of shape {value.shape} does not fit rewards of shape {batch_shape}"
            ) from None
    if isinstance(info, np.ndarray | Sequence) and not isinstance(info, str | bytes):
        flat = np.asarray(info, dtype=object).reshape(-1)
        if required and not all(isinstance(i, Mapping) and "failure" in i for i in flat):
            raise EnvArgumentError(_MISSING_FAILURE.format("got a batch with an info without it"))
        values = [float(bool(i.get("failure", False))) if isinstance(i, Mapping) else 0.0 for i in flat]
        if len(values) != math.prod(batch_shape):
            raise EnvArgumentError(f"compute_reward: {len(values)} infos for rewards of shape {batch_shape}")
        return np.asarray(values, dtype=float).reshape(batch_shape)
    if required:
        raise EnvArgumentError(_MISSING_FAILURE.format(f"got {type(info).__name__}"))
    return np.zeros(batch_shape)


_MISSING_FAILURE = (
    "compute_reward: with a failure_penalty the reward needs info['failure'] of every step (pass the steps' infos,"
    " as hindsight replay buffers do); {}"
)
