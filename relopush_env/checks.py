"""Checks of input values, each written once: numbers, and mappings with required and optional keys.

Scenario files (:mod:`relopush_env.scenario`) and configurations (:mod:`relopush_env.config`) check what they read
with these functions, so that a bad value gets the same one-line message wherever it is read: what it is (the
file and the field), what was expected, and the value, cut to 40 characters (docs/design.md section 2). Each
caller passes the exception class it raises (``ScenarioError``, ``ConfigError``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, SupportsFloat, cast

import numpy as np

from relopush_env.errors import RelopushError

#: The types read as numbers: Python's and NumPy's integers and floats (a bool never is one).
NUMBER_TYPES: tuple[type, ...] = (int, float, np.integer, np.floating)


def _cut_repr(value: Any) -> str | None:
    """``repr`` of a value cut to 40 characters, or ``None`` when it has none."""
    try:
        text = repr(value)
    except (RecursionError, ValueError):  # nested too deeply; an integer of too many digits
        return None
    return text if len(text) <= 40 else text[:37] + "..."


def show(value: Any) -> str:
    """A value as messages show it: its ``repr`` cut to 40 characters (``'abc'``, ``[[[[...``)."""
    text = _cut_repr(value)
    return f"a {type(value).__name__} too large to show" if text is None else text


def describe(value: Any) -> str:
    """A value with its type, as messages show it: ``str 'abc'``, ``list [1, 2]`` (the repr cut as by :func:`show`)."""
    text = _cut_repr(value)
    return f"a {type(value).__name__} too large to show" if text is None else f"{type(value).__name__} {text}"


def as_float(value: Any, types: type | tuple[type, ...] = NUMBER_TYPES) -> float | None:
    """A number as a float, or ``None`` when the value is no number of ``types``.

    Bools are never numbers; an integer beyond the float range is infinite (``float()`` would overflow), so
    :func:`math.isfinite` of the result is the finiteness check of every number.
    """
    if isinstance(value, bool) or not isinstance(value, types):
        return None
    try:
        return float(cast(SupportsFloat, value))  # one of the number types
    except OverflowError:
        return math.inf


def check_number(
    value: Any, what: str, error: type[RelopushError], *, limit: float | None = None, text: str | None = None
) -> float:
    """A finite number of magnitude at most ``limit``, as a float.

    Args:
        value: The value: a Python or NumPy integer or float (:data:`NUMBER_TYPES`).
        what: What the value is (``"s.json: objects[0].pose[1]"``), the start of the message.
        error: The exception class raised.
        limit: Largest magnitude allowed (``None``: any finite number).
        text: The value as written, shown instead of ``value`` (a number parsed from text).

    Raises:
        error: ``"<what>: expected a number, got <value>"``, ``"... expected a finite number ..."`` or ``"...
            expected a number of magnitude at most <limit> ..."``.
    """
    v = as_float(value)
    if v is not None and math.isfinite(v) and (limit is None or abs(v) <= limit):
        return v
    if v is None:
        expected = "a number"
    elif not math.isfinite(v):
        expected = "a finite number"
    else:
        expected = f"a number of magnitude at most {limit:g}"
    raise error(f"{what}: expected {expected}, got {show(value if text is None else text)}")


def check_keys(
    value: Mapping[Any, Any],
    what: str,
    known: Sequence[str],
    required: Sequence[str],
    error: type[RelopushError],
    *,
    of: str = "",
    shown: Callable[[Any], str] = show,
) -> None:
    """Check the keys of a mapping: each one of ``known``, none of ``required`` missing.

    Args:
        value: The mapping.
        what: What the mapping is (``"s.json: objects[0]"``), the start of the message.
        known: Every key allowed, in the order the message lists them.
        required: The keys that must be present (a mapping whose missing keys are checked elsewhere passes none).
        error: The exception class raised.
        of: Said after the key, e.g. ``" for RobotSpec"``.
        shown: How the message shows an unknown key (default :func:`show`).

    Raises:
        error: ``"<what>: unknown key <key><of> (known keys: <known>)"`` for the first unknown key in the
            mapping's order, else ``"<what>: missing key <key><of>"`` for the first missing one.
    """
    for key in value:
        if key not in known:
            raise error(f"{what}: unknown key {shown(key)}{of} (known keys: {', '.join(known)})")
    for key in required:
        if key not in value:
            raise error(f"{what}: missing key {key!r}{of}")
