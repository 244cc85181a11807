"""The instance selection grammar of scenario targets: ``base``, ``base#i``, ``base#start:stop``.

A target names a base (a family such as ``boss-8`` or ``gen-eval-8``, or a file) and optionally a selection of
its instances after a ``#`` (DESIGN section 3.1): ``boss-13#7`` is one instance, ``boss-8#0:20`` a slice, and
``path.txt#7`` line 7 of a legacy file. Indices count from 0 and never from the end. What a base names is
resolved by :func:`relopush_env.scenario.load_scenarios`; this module only reads the selection and checks it
against the number of instances there are.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from relopush_env.checks import show
from relopush_env.errors import ScenarioError

_TARGET = re.compile(r"^(?P<base>.+?)(?:#(?P<sel>[^#]*))?$")

#: A selection: every instance (``None``), one index, or a slice of indices without a step.
Selection = slice | int | None


def split_target(target: str) -> tuple[str, Selection]:
    """The base of a target and the selection after its ``#`` (``"boss-8#0:20"`` -> ``("boss-8", slice(0, 20))``).

    Raises:
        ScenarioError: An empty target, or a selector that is neither ``#i`` nor ``#start:stop``.
    """
    m = _TARGET.match(target)
    if m is None:
        raise ScenarioError(f"empty scenario target {target!r}")
    return m.group("base"), _selection(m.group("sel"), target)


def _selection(sel: str | None, target: str) -> Selection:
    if sel is None:
        return None
    m = re.fullmatch(r"\s*(-?\d+)\s*", sel)
    if m:
        return int(m.group(1))
    m = re.fullmatch(r"\s*(-?\d*)\s*:\s*(-?\d*)\s*", sel)
    if m:
        return slice(int(m.group(1)) if m.group(1) else None, int(m.group(2)) if m.group(2) else None)
    raise ScenarioError(f"{target}: bad instance selector #{show(sel)}: expected #i or #start:stop")


def describe_range(size: int) -> str:
    """The instances there are, for messages: ``there are 100, #0 to #99``, ``there is 1, #0``, ``there are none``."""
    if size == 0:
        return "there are none"
    return f"there are {size}, #0 to #{size - 1}" if size > 1 else "there is 1, #0"


def select_indices(selection: Selection, size: int, target: str) -> Sequence[int]:
    """The indices a selection names among ``size`` instances: all (``None``), ``#i`` or ``#start:stop``.

    Indices count from 0 and never wrap: ``#-1`` is an error, not the last instance. A slice's stop may lie
    beyond the end (``#0:500`` of 100 instances names all 100), but a selection that names nothing is an error.

    Args:
        selection: ``None`` (every instance), an index, or a slice without a step.
        size: Number of instances.
        target: The target as written, for messages (``boss-8#5:2``).

    Raises:
        ScenarioError: Naming the target and the valid range: no instances at all, a negative index or bound, an
            index at or beyond ``size``, or a slice that names no instance.
    """
    if selection is None:
        if size == 0:
            raise ScenarioError(f"{target}: holds no instance (the file is empty)")
        return range(size)
    if isinstance(selection, int):
        if not 0 <= selection < size:
            raise ScenarioError(f"{target}: no instance #{selection} ({describe_range(size)})")
        return [selection]
    for bound in (selection.start, selection.stop):
        if bound is not None and bound < 0:
            raise ScenarioError(
                f"{target}: instance numbers count from 0 and never from the end, got {bound} ({describe_range(size)})"
            )
    indices = range(size)[selection]
    if not indices:
        raise ScenarioError(f"{target}: the selection would name no instance ({describe_range(size)})")
    return indices
