"""Loading and saving scenarios: targets (``boss-8#0:20``, ``gen-eval-8#3``, ``path.txt#7``) and scenario files.

A target names the scenarios of a published family (:mod:`relopush_env.scenario.catalogue`), of a generated
family (:mod:`relopush_env.families`), of a legacy ``.txt`` file (:mod:`relopush_env.scenario.legacy`), or the one
scenario of a ``.json`` / ``.yaml`` file, with a selection of instances after a ``#``
(:mod:`relopush_env.scenario.selection`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from relopush_env.checks import show
from relopush_env.errors import ScenarioError
from relopush_env.files import atomic_write_text
from relopush_env.reading import parse_json, parse_yaml, read_text
from relopush_env.scenario.catalogue import BOSS_WORKSPACE, FAMILIES
from relopush_env.scenario.legacy import read_legacy_selection
from relopush_env.scenario.model import Scenario
from relopush_env.scenario.selection import split_target


def load_scenarios(target: str | Path) -> list[Scenario]:
    """Load the scenarios a target names (at least one).

    Targets: a family (``boss-8``, every instance; or a generated family such as ``gen-eval-8``, see
    :mod:`relopush_env.families`), ``family#i``, ``family#a:b`` (a slice), a legacy ``.txt`` file (optionally
    ``#i`` or ``#a:b``), or a ``.json`` / ``.yaml`` scenario file. Indices count from 0
    (:func:`~relopush_env.scenario.selection.select_indices`).

    Raises:
        ScenarioError: Unknown family, missing file, bad selector, a selection or file that names no instance,
            malformed content; the message names it.
    """
    text = str(target)
    base, sel = split_target(text)
    if base in FAMILIES:
        fam = FAMILIES[base]
        return read_legacy_selection(fam.path, sel, text, fam.name, fam.workspace, fam.robot_spec)
    # relopush_env.families builds on the generator and the selections of this package: imported at the top, it
    # would import itself through this package.
    from relopush_env.families import family_names, load_family

    if base in family_names():
        return load_family(base).instances(sel)
    path = Path(base)
    suffix = path.suffix.lower()
    if suffix in (".json", ".yaml", ".yml"):
        if sel is not None:
            raise ScenarioError(f"{text}: a {suffix} file holds one scenario; drop the #selector")
        return [load_scenario_file(path)]
    if suffix == ".txt":
        return read_legacy_selection(path, sel, text, path.stem, BOSS_WORKSPACE, "mushr")
    fams = ", ".join((*FAMILIES, *family_names()))
    raise ScenarioError(
        f"unknown scenario target {show(text)}: expected a family ({fams}), family#i, or a .json/.yaml/.txt file"
    )


@dataclass(frozen=True)
class SuiteInstance:
    """An instance of a suite of targets (:func:`load_suites`).

    Attributes:
        scenario: The instance.
        suite: The target it was selected by (``boss-8#0:20``, a file).
    """

    scenario: Scenario
    suite: str


def load_suites(suites: Sequence[str], limit: int | None = None) -> list[SuiteInstance]:
    """The instances of each suite target (the first ``limit`` of each), in order, each name once.

    Batch commands key their rows and files by instance name, so a name must name one scenario.

    Raises:
        ScenarioError: A bad target, two different scenarios of the same name, or suites that name no instance.
    """
    out: list[SuiteInstance] = []
    seen: dict[str, str] = {}
    for target in suites:
        found = load_scenarios(target)
        for sc in found[:limit] if limit is not None else found:
            digest = sc.digest()
            if sc.name not in seen:
                seen[sc.name] = digest
                out.append(SuiteInstance(sc, target))
            elif seen[sc.name] != digest:
                raise ScenarioError(f"{target}: two different scenarios are both named {sc.name!r}; rename one")
    if not out:
        raise ScenarioError(f"the suites {' '.join(suites)} name no instance")
    return out


def load_scenario(target: str | Path) -> Scenario:
    """Load exactly one scenario (``boss-13#7``, ``file.json``, ``file.txt#3``).

    Raises:
        ScenarioError: The target names no scenario or more than one.
    """
    found = load_scenarios(target)
    if len(found) != 1:
        raise ScenarioError(f"{target}: names {len(found)} scenarios; select one with #i")
    return found[0]


def load_scenario_file(path: str | Path) -> Scenario:
    """Load a scenario from a ``.json``, ``.yaml`` or ``.yml`` file.

    Raises:
        ScenarioError: One line naming the file: unreadable or not UTF-8, syntax errors (with line and column),
            nesting too deep, and model violations (naming the field).
    """
    p = Path(path)
    text = read_text(p, ScenarioError)
    if p.suffix.lower() == ".json":
        data = parse_json(text, str(p), ScenarioError)
    else:
        data = parse_yaml(text, str(p), ScenarioError)
    return Scenario.from_dict(data, where=str(p))


def save_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write a scenario as JSON (``.json``) or YAML (``.yaml``/``.yml``), atomically."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".json":
        return atomic_write_text(p, scenario.to_json())
    if suffix in (".yaml", ".yml"):
        return atomic_write_text(p, yaml.safe_dump(scenario.to_dict(), sort_keys=False))
    raise ScenarioError(f"{p}: unknown scenario file type {suffix!r}: use .json, .yaml or .yml")
