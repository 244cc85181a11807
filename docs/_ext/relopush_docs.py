"""Sphinx extension of the relopush documentation: the reference pages written from the code itself.

Every reference page that can be generated is generated at build time, so that it cannot drift from the code:

* ``.. relopush-env:: ID``: the page of one registered environment id (``relopush_env.ENVIRONMENTS``): the
  registration, the spaces of an environment made with its defaults (one table per value of ``obs_type`` when its
  configuration has that field), the Gymnasium-style sections of its class docstring (``## Rewards``, ``## Episode
  End``, ...; the module docstring when the class has none), and every keyword argument of ``gymnasium.make`` with
  the default the id gets (its configuration file) and the description from its configuration dataclass.
* ``.. relopush-env-table::``: one row per registered id, linking its page.
* ``.. relopush-planners::``: the shipped planners (``configs/planner/*.yaml``) and, per algorithm of the registry
  (:mod:`planner.registry`), its configuration class with every field, default and description.
* ``.. relopush-cli::``: every sub-command of ``relopush`` from the real parsers (:func:`scripts.cli.build_parser`):
  its usage, description, and each argument with its help, as ``.. option::`` entries.
* ``.. relopush-api:: PACKAGE``: an ``automodule`` section per public module of a package.
* ``.. tested-as::``: the replacements with which ``tests/docs/test_tutorials.py`` runs a tutorial's code blocks
  (one ``OLD -> NEW`` a line), shown to the reader as a note.

Whatever the generated pages cannot describe is a warning, so that ``make docs`` (``-W``) fails: a registered id
without a page, a configuration field without a description, a command-line argument without help.
"""

from __future__ import annotations

import argparse
import builtins
import dataclasses
import importlib
import inspect
import json
import pkgutil
import re
import types
import typing
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, ClassVar, Literal, get_args, get_origin, get_type_hints

from docutils import nodes
from docutils.statemachine import StringList
from sphinx import addnodes
from sphinx.application import Sphinx
from sphinx.environment import BuildEnvironment
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import find_pending_xref_condition, nested_parse_with_titles

from relopush_env.config import config_dir, read_yaml_mapping, to_mapping, type_name

logger = logging.getLogger(__name__)

#: Section underlines below a page title (``=``), in the order the generated sections nest.
UNDERLINES = "-~^"
#: Width of generated ``usage:`` lines.
USAGE_WIDTH = 88
#: The separator of a ``tested-as`` line.
TESTED_AS_ARROW = " -> "
#: An entry of a Google-style ``Attributes:`` section: ``    name: text``.
ATTRIBUTE = re.compile(r"^    (\w+): ?(.*)$")
#: Names of Python's builtins (``object``, ``int``): no page here documents them.
BUILTIN_NAMES = frozenset(n for n in dir(builtins) if not n.startswith("_"))
#: A Gymnasium-style docstring heading: ``## Rewards``.
HEADING = re.compile(r"^(\s*)## (\S.*)$")


# ------------------------------------------------------------------------------------------------ helpers


def heading(title: str, level: int) -> list[str]:
    """A reST section title at ``level`` below the page title (0: the first level)."""
    return [title, UNDERLINES[level] * len(title), ""]


def literal(value: Any) -> str:
    """A value as reST inline code in JSON, as a YAML file or ``gymnasium.make`` takes it (``null``, lists)."""
    return f"``{json.dumps(plain(value), default=str)}``"


def plain(value: Any) -> Any:
    """A configuration value as plain Python: dataclasses as dicts, tuples as lists."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_mapping(value)
    return [plain(v) for v in value] if isinstance(value, tuple | list) else value


def entries(lines: Iterable[str], entry: re.Pattern[str]) -> dict[str, str]:
    """``name: text`` entries (``entry`` matches a first line: name, text), each continued on the lines after it."""
    found: dict[str, str] = {}
    name = None
    for line in lines:
        m = entry.match(line)
        if m:
            name = m.group(1)
            found[name] = m.group(2)
        elif name is not None and line.strip():
            found[name] += " " + line.strip()
    return found


def one_line(text: str) -> str:
    """Text joined into one line (a list-table cell of a generated table)."""
    return " ".join(text.split())


def escape(text: str) -> str:
    """Plain text (argparse help, YAML comments) made safe for reST: inline-markup characters escaped."""
    return re.sub(r"([\\*`|_\[\]<>])", r"\\\1", text)


def list_table(header: Sequence[str] | None, rows: Sequence[Sequence[str]], widths: Sequence[int]) -> list[str]:
    """A ``list-table`` (class ``generated``: the stylesheet holds it to ``widths``); cells are reST."""
    lines = [".. list-table::", f"   :header-rows: {0 if header is None else 1}", "   :class: generated"]
    lines += [f"   :widths: {' '.join(str(w) for w in widths)}", ""]
    for row in rows if header is None else [header, *rows]:
        for i, cell in enumerate(row):
            lines.append(f"   {'* -' if i == 0 else '  -'} {cell if cell else ' '}")
    return [*lines, ""]


def docstring_attributes(cls: type) -> dict[str, str]:
    """The ``Attributes:`` entries of a class's Google-style docstring and of its bases' (the nearest wins)."""
    found: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        lines = inspect.cleandoc(klass.__dict__.get("__doc__") or "").splitlines()
        if "Attributes:" not in lines:
            continue
        section = lines[lines.index("Attributes:") + 1 :]
        end = next((i for i, line in enumerate(section) if line and not line.startswith(" ")), len(section))
        found.update(entries(section[:end], ATTRIBUTE))
    return found


@dataclasses.dataclass(frozen=True)
class FieldRow:
    """One documented configuration field: its dotted name, type, value and description."""

    name: str
    type: str
    value: Any
    description: str


def config_rows(cls: type, values: Any, prefix: str = "", where: str = "") -> Iterator[FieldRow]:
    """Every field of a configuration dataclass, nested dataclasses flattened to dotted names.

    ``values`` is an instance (the values shown) or ``None`` (the class defaults). A field without a description
    is a warning.
    """
    hints = get_type_hints(cls)
    described = docstring_attributes(cls)
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        name = prefix + f.name
        value = getattr(values, f.name) if values is not None else _default(f)
        description = described.get(f.name, "")
        if not description:
            logger.warning("%s: field %r of %s has no description (Attributes: in its docstring)", where, name,
                           cls.__qualname__)  # fmt: skip
        yield FieldRow(name, type_name(hints[f.name]), value, description)
        nested = _dataclass_of(hints[f.name])
        if nested is not None:
            inner = value if dataclasses.is_dataclass(value) else None
            yield from config_rows(nested, inner if inner is not None else nested(), name + ".", where)


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _dataclass_of(tp: Any) -> type | None:
    """The dataclass of a field type (``X`` or ``X | None``), else ``None``."""
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return tp
    if get_origin(tp) in (typing.Union, types.UnionType):
        inner = [a for a in get_args(tp) if dataclasses.is_dataclass(a)]
        if len(inner) == 1:
            return typing.cast(type, inner[0])
    return None


def field_table(rows: Sequence[FieldRow], value_header: str = "Default") -> list[str]:
    """The table of configuration fields: name, type, value, description."""
    cells = []
    for r in rows:
        value = "(required)" if r.value is dataclasses.MISSING else literal(r.value)
        if dataclasses.is_dataclass(r.value):
            value = "(the keys below)"
        cells.append([f"``{r.name}``", escape(r.type), value, one_line(r.description)])
    return list_table(["Key", "Type", value_header, "Description"], cells, (25, 13, 14, 48))


def gymnasium_sections(doc: str) -> list[tuple[str, list[str]]]:
    """The ``## Heading`` sections of a Gymnasium-style docstring: (title, body lines), in order."""
    sections: list[tuple[str, list[str]]] = []
    for line in inspect.cleandoc(doc).splitlines():
        m = HEADING.match(line)
        if m and not m.group(1):
            sections.append((m.group(2).strip(), []))
        elif sections:
            sections[-1][1].append(line)
    return sections


def rubric_headings(app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """``autodoc-process-docstring``: Gymnasium-style ``## Heading`` lines of a docstring become rubrics."""
    for i, line in enumerate(lines):
        m = HEADING.match(line)
        if m:
            lines[i] = f"{m.group(1)}.. rubric:: {m.group(2)}"


def readable_defaults(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, signature: str | None, annotation: str | None
) -> tuple[str | None, str | None] | None:
    """``autodoc-process-signature``: a function default shows as its name, not ``<function f>``.

    A dataclass's generated ``__init__`` has no source for ``autodoc_preserve_defaults`` to read, and the repr is
    no Python the signature parser reads (the whole signature would then show as raw text).
    """
    if signature is None or "<function " not in signature:
        return None
    return re.sub(r"<function ([\w.<>]+)(?: at 0x[0-9a-f]+)?>", r"\1", signature), annotation


def skip_function_fields(app: Sphinx, what: str, name: str, obj: Any, skip: bool, options: Any) -> bool | None:
    """``autodoc-skip-member``: a class attribute that holds a function of another name is no method.

    Such a member is a dataclass field whose default is a function (a sort key); the class's ``Attributes:``
    section documents it, and autodoc would document it again as a method with that function's docstring.
    """
    if what == "class" and inspect.isfunction(obj) and obj.__name__ != name:
        return True
    return None


def unlink_builtins(app: Sphinx, doctree: nodes.document) -> None:
    """``doctree-read``: references to builtins (``object`` in a type) stay plain text.

    With no inventory of Python's own documentation (the build has no network), Sphinx would otherwise take any
    documented attribute of that name as the target (``Goal.object`` for the type ``object``).
    """
    for node in list(doctree.findall(addnodes.pending_xref)):
        if node.get("refdomain") == "py" and node.get("reftarget") in BUILTIN_NAMES:
            # python_use_unqualified_type_names wraps the text in conditions: keep the text of any outcome.
            shown = find_pending_xref_condition(node, "*")
            node.replace_self(shown.children if shown is not None else node.children)


class GeneratedDirective(SphinxDirective):
    """A directive whose content is reST generated by :meth:`lines`, parsed with titles."""

    def lines(self) -> list[str]:
        """The generated reST."""
        raise NotImplementedError

    def run(self) -> list[nodes.Node]:
        """Parse the generated reST into nodes (sections allowed)."""
        node = nodes.section()
        node.document = self.state.document
        source = f"<{self.name} {' '.join(self.arguments)}>"
        nested_parse_with_titles(self.state, StringList(self.lines(), source), node)
        return list(node.children)


# ------------------------------------------------------------------------------------------------ environments


def registrations() -> dict[str, Any]:
    """The registered ids, by id."""
    import relopush_env

    return {r.id: r for r in relopush_env.ENVIRONMENTS}


def page_name(env_id: str) -> str:
    """The document name of an id's page under ``environments/`` (``relopush/PushOne-v0`` -> ``push-one-v0``)."""
    name = env_id.split("/", 1)[1]
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "-", name).lower()


def entry_class(entry_point: str) -> type:
    """The class an entry point ``module:Name`` names."""
    module, _, name = entry_point.partition(":")
    cls: type = getattr(importlib.import_module(module), name)
    return cls


def make_env(env_id: str, **kwargs: Any) -> Any:
    """The environment of an id, made without the wrappers of ``gymnasium.make``."""
    import gymnasium as gym

    return gym.make(env_id, disable_env_checker=True, **kwargs).unwrapped


def space_rows(space: Any, key: str = "") -> list[list[str]]:
    """One row per leaf space: key, kind, shape, dtype, bounds."""
    from gymnasium import spaces

    if isinstance(space, spaces.Dict):
        return [row for k, sub in space.spaces.items() for row in space_rows(sub, k)]
    if isinstance(space, spaces.Discrete):
        return [
            [
                key,
                "Discrete",
                f"``{space.n}``",
                f"``{space.dtype}``",
                f"``{space.start}`` to ``{space.start + space.n - 1}``",
            ]
        ]
    if isinstance(space, spaces.Box):
        lo, hi = space.low, space.high
        if lo.size and (lo == lo.flat[0]).all() and (hi == hi.flat[0]).all():
            bounds = f"``[{lo.flat[0]:g}, {hi.flat[0]:g}]``"
        else:
            bounds = f"per element, within ``[{lo.min():g}, {hi.max():g}]``"
        return [[key, "Box", f"``{tuple(space.shape)}``", f"``{space.dtype}``", bounds]]
    return [[key, type(space).__name__, f"``{space.shape}``", f"``{space.dtype}``", ""]]


def spaces_table(space: Any, name: str) -> list[str]:
    """The table of one space: a row per leaf (per key of a ``Dict``), named ``name`` and the key."""
    rows = [[f"{name} ``{key}``" if key else name, *rest] for key, *rest in space_rows(space)]
    return list_table(["Space", "Kind", "Shape", "dtype", "Bounds"], rows, (22, 10, 14, 12, 42))


class EnvDirective(GeneratedDirective):
    """``.. relopush-env:: ID``: the reference page body of one registered id (module docstring)."""

    required_arguments = 1

    def lines(self) -> list[str]:
        """Registration, spaces, the docstring's sections, keyword arguments."""
        env_id = self.arguments[0]
        reg = registrations().get(env_id)
        if reg is None:
            logger.warning("%s is not a registered id", env_id, location=self.get_location())
            return []
        documented(self.env).setdefault(self.env.docname, set()).add(env_id)
        cls = entry_class(reg.entry_point)
        env = make_env(env_id)
        config = env.config
        summary, intro, sections = environment_doc(cls)
        out = [summary, "", *intro, ""]
        out += heading("At a glance", 0)
        out += [
            ".. code-block:: python",
            "",
            "   import gymnasium as gym",
            "   import relopush_env  # registers relopush/...",
            "",
            f'   env = gym.make("{env_id}")',
            "",
        ]
        registration = [
            ["Class", f":class:`~{cls.__module__}.{cls.__qualname__}`"],
            ["Registered keyword arguments", literal(reg.kwargs) if reg.kwargs else "none"],
            ["Configuration", f":class:`~{type(config).__module__}.{type(config).__qualname__}`"],
            ["``max_episode_steps``", f"``{reg.max_episode_steps}``"],
            ["Vector entry point", f"``{reg.vector_entry_point}``"],
            ["Render modes", ", ".join(f"``{m}``" for m in env.metadata.get("render_modes", [])) or "none"],
        ]
        reset_options: Sequence[str] = getattr(cls, "reset_options", ())
        if reset_options:
            registration.append(["``reset(options=...)`` keys", ", ".join(f"``{k}``" for k in reset_options)])
        out += list_table(None, registration, (30, 70))
        out += ['The spaces of ``gym.make("' + env_id + '")`` with its defaults, as this build makes them:', ""]
        out += spaces_table(env.action_space, "action")
        obs_types = _literal_field(type(config), "obs_type")
        if obs_types:
            # One observation space per obs_type, each from an environment made with it.
            for value in obs_types:
                variant = env if value == config.obs_type else make_env(env_id, obs_type=value)
                out += [
                    f"With ``obs_type={value!r}``" + (" (the default)" if value == config.obs_type else "") + ":",
                    "",
                ]
                out += spaces_table(variant.observation_space, "observation")
                if variant is not env:
                    variant.close()
        else:
            out += spaces_table(env.observation_space, "observation")
        out += self._docstring_sections(sections)
        out += heading("Keyword arguments", 0)
        out += self._kwargs(env_id, cls, config)
        env.close()
        return out

    def run(self) -> list[nodes.Node]:
        """Parse the page with the environment class as the current Python class, as in its API page.

        Roles of the docstring sections, such as :meth:`compute_reward`, then resolve against the class.
        """
        reg = registrations().get(self.arguments[0])
        if reg is None:
            return super().run()
        module, _, name = reg.entry_point.partition(":")
        saved = {k: self.env.ref_context.get(k) for k in ("py:module", "py:class")}
        self.env.ref_context.update({"py:module": module, "py:class": name})
        try:
            return super().run()
        finally:
            for key, value in saved.items():
                if value is None:
                    self.env.ref_context.pop(key, None)
                else:
                    self.env.ref_context[key] = value

    def _docstring_sections(self, sections: list[tuple[str, list[str]]]) -> list[str]:
        out: list[str] = []
        for title, body in sections:
            out += heading(title, 0)
            out += [*body, ""]
        return out

    def _kwargs(self, env_id: str, cls: type, config: Any) -> list[str]:
        init = inspect.signature(cls).parameters
        out = [
            f'Every keyword argument of ``gymnasium.make("{env_id}", ...)``, with the value this id gets'
            " when it is not given.",
            "",
        ]
        rows = [["``render_mode``", "str or None", "``None``", "``None`` or one of the render modes above."]]
        if "config" in init:
            rows.append(
                [
                    "``config``",
                    "str",
                    literal(registrations()[env_id].kwargs.get("config", getattr(cls, "config_name", None))),
                    "A configuration name of ``configs/env`` or a YAML file; the keys below override it.",
                ]
            )
        out += list_table(["Argument", "Type", "Default", "Description"], rows, (25, 13, 14, 48))
        fields = list(config_rows(type(config), config, where=env_id))
        nested = next((r for r in fields if "." in r.name), None)
        how = ""
        if nested is not None:
            outer, _, inner = nested.name.partition(".")
            how = f"; a nested key is given as a mapping (``{outer}={{{inner!r}: {plain(nested.value)!r}}}``)"
        out += [f"Keys of :class:`~{type(config).__module__}.{type(config).__qualname__}`{how}:", ""]
        out += field_table(fields)
        return out


def environment_doc(cls: type) -> tuple[str, list[str], list[tuple[str, list[str]]]]:
    """The summary line, the paragraphs before the first heading, and the ``## Heading`` sections of an environment.

    They come from the class docstring when it has Gymnasium-style sections, else from its module's docstring
    (``relopush/Rearrange-v0`` documents itself in its module).
    """
    doc = inspect.getdoc(cls) or ""
    if not gymnasium_sections(doc):
        doc = inspect.getdoc(inspect.getmodule(cls)) or doc
    lines = doc.splitlines()
    first = next((i for i, line in enumerate(lines) if HEADING.match(line)), len(lines))
    return (lines[0] if lines else ""), lines[1:first], gymnasium_sections(doc)


def _literal_field(cls: type, name: str) -> tuple[Any, ...]:
    """The values of a ``Literal`` field of a dataclass (empty when it has no such field)."""
    if not any(f.name == name for f in dataclasses.fields(cls)):
        return ()
    tp = get_type_hints(cls)[name]
    return get_args(tp) if get_origin(tp) is Literal else ()


class EnvTableDirective(GeneratedDirective):
    """``.. relopush-env-table::``: every registered id with its task, step limit and page.

    The content gives each id's task, one ``ID: text`` entry per id (continued on indented lines); a registered id
    without an entry, or an entry for an id that is not registered, is a warning.
    """

    has_content = True

    def lines(self) -> list[str]:
        """One row per registered id, in the order of the registry."""
        tasks = entries(self.content, re.compile(r"^(\S+): (.*)$"))
        known = registrations()
        for env_id in sorted(set(tasks) - set(known)):
            logger.warning("relopush-env-table: %s is not a registered id", env_id, location=self.get_location())
        rows = []
        for env_id, reg in known.items():
            if env_id not in tasks:
                logger.warning("relopush-env-table: no task for %s", env_id, location=self.get_location())
            rows.append([f":doc:`{env_id} <{page_name(env_id)}>`", tasks.get(env_id, ""), f"{reg.max_episode_steps}"])
        return list_table(["Id", "Task", "Step limit"], rows, (26, 62, 12))


def documented(env: BuildEnvironment) -> dict[str, set[str]]:
    """The ids documented so far, by document (kept on the build environment)."""
    if not hasattr(env, "relopush_env_pages"):
        env.relopush_env_pages = {}  # type: ignore[attr-defined]
    pages: dict[str, set[str]] = env.relopush_env_pages  # type: ignore[attr-defined]
    return pages


def purge_doc(app: Sphinx, env: BuildEnvironment, docname: str) -> None:
    """``env-purge-doc``: forget what a re-read document documented."""
    documented(env).pop(docname, None)


def merge_info(app: Sphinx, env: BuildEnvironment, docnames: set[str], other: BuildEnvironment) -> None:
    """``env-merge-info``: take over what a parallel reader documented."""
    documented(env).update(documented(other))


def check_consistency(app: Sphinx, env: BuildEnvironment) -> None:
    """``env-check-consistency``: every registered id has a page, and no id has two."""
    pages = documented(env)
    seen = [i for ids in pages.values() for i in ids]
    for env_id in registrations():
        if env_id not in seen:
            logger.warning("registered id %s has no page: add environments/%s.rst with '.. relopush-env:: %s'",
                           env_id, page_name(env_id), env_id)  # fmt: skip
        elif seen.count(env_id) > 1:
            logger.warning("registered id %s has more than one page", env_id)


# ------------------------------------------------------------------------------------------------ scenarios


class FamiliesDirective(GeneratedDirective):
    """``.. relopush-families::``: the published benchmark families and the generated families, as shipped."""

    def lines(self) -> list[str]:
        """Two tables: the published families, the generated ones."""
        from relopush_env.families import family_names, load_family
        from relopush_env.scenario import FAMILIES, load_scenarios

        published = []
        for name, family in FAMILIES.items():
            ws = family.workspace
            published.append(
                [
                    f"``{name}``",
                    f"{len(load_scenarios(name))}",
                    f"{ws.x_max - ws.x_min:g} x {ws.y_max - ws.y_min:g} m",
                    f"``{family.robot_spec}``",
                    escape(family.paper),
                ]
            )
        out = ["The published benchmark families (``relopush_env/data/benchmarks``, with their provenance README):", ""]
        out += list_table(["Family", "Instances", "Workspace", "Robot", "From"], published, (14, 12, 18, 16, 40))
        generated = []
        for name in family_names():
            f = load_family(name)
            rooms = ", ".join(f"{w:g} x {h:g}" for w, h in f.rooms)
            boxes = ", ".join(f"{a:g} x {b:g}" for a, b in f.box_sizes)
            goals = "made by pushes (witnessed)" if f.is_witnessed else f"``{f.goals}``"
            generated.append(
                [
                    f"``{name}``",
                    f.purpose,
                    f"{f.size:,}",
                    f"{f.n_boxes[0]}-{f.n_boxes[1]}" if f.n_boxes[0] != f.n_boxes[1] else f"{f.n_boxes[0]}",
                    f"rooms {rooms} m; boxes {boxes} m; goals {goals}",
                    escape(yaml_comment(config_dir("families") / f"{name}.yaml")),
                ]
            )
        out += ["The generated families (``configs/families/*.yaml``; instance ``i`` is fixed by the family's seed and"
                " ``i`` alone):", ""]  # fmt: skip
        out += list_table(["Family", "Purpose", "Instances", "Boxes", "Drawn from", "What it is for"], generated,
                          (14, 10, 10, 8, 24, 34))  # fmt: skip
        return out


class SplitsDirective(GeneratedDirective):
    """``.. relopush-splits::``: the shipped evaluation splits (``configs/splits/*.yaml``)."""

    def lines(self) -> list[str]:
        """One row per split: its level and environment, what it holds, its description."""
        from agents.evaluation.splits import load_split, split_names

        rows = []
        for name in split_names():
            split = load_split(name)
            if split.seeds is not None:
                first, count = split.seeds.first, split.seeds.count
                holds = f"episode seeds {first:,} to {first + count - 1:,} ({count:,} episodes)"
            else:
                holds = ", ".join(f"``{t}``" for t in split.targets)
            rows.append([f"``{name}``", f"{split.level} (``{split.env}``)", holds, escape(split.description)])
        return list_table(["Split", "Level", "Rooms or episodes", "What"], rows, (14, 26, 26, 34))


# ------------------------------------------------------------------------------------------------ planners


def yaml_comment(path: Path) -> str:
    """The leading ``#`` comment lines of a YAML file, joined."""
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    return " ".join(lines)


class PlannersDirective(GeneratedDirective):
    """``.. relopush-planners::``: the shipped planners, then each algorithm's configuration fields."""

    def lines(self) -> list[str]:
        """The planners table and one section per algorithm."""
        from planner.registry import BUILTIN_ALGORITHMS, find_algorithm, load_planner_config, planner_names

        rows = []
        for name in planner_names():
            path = config_dir("planner") / f"{name}.yaml"
            data = read_yaml_mapping(path)
            load_planner_config(name)  # a file the loader refuses is no planner to document
            settings = {k: v for k, v in data.items() if k not in ("name", "algorithm")}
            rows.append(
                [
                    f"``{name}``",
                    f"``{data['algorithm']}``",
                    "; ".join(f"``{k}: {json.dumps(v)}``" for k, v in settings.items()) or " ",
                    escape(yaml_comment(path)),
                ]
            )
        out = list_table(["Planner", "Algorithm", "Settings of its file", "What it is"], rows, (12, 10, 28, 50))
        for algorithm_name, module in BUILTIN_ALGORITHMS.items():
            algorithm = find_algorithm(algorithm_name)
            config = algorithm.config
            out += [f".. _algorithm-{algorithm_name}:", ""]
            out += heading(f"algorithm: {algorithm_name}", 0)
            if algorithm.summary:
                out += [algorithm.summary, ""]
            out += [
                f"Module :mod:`{module}`; configuration :class:`~{config.__module__}.{config.__qualname__}`"
                + (
                    "; planning options " + ", ".join(f"``{o}``" for o in algorithm.options)
                    if algorithm.options
                    else "; no planning options"
                )
                + ". Nested keys are written as mappings in the file (``prerelocation: {mode: seeded}``).",
                "",
            ]
            out += field_table(list(config_rows(config, None, where=f"algorithm {algorithm_name}")))
        return out


# ------------------------------------------------------------------------------------------------ command line


def subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, argparse.ArgumentParser]]:
    """The sub-parsers of a parser, in the order ``--help`` lists them."""
    # argparse has no public way to walk its parsers; _actions is where every argparse parser keeps them.
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return list(action.choices.items())
    return []


def usage(parser: argparse.ArgumentParser) -> str:
    """The ``usage:`` text of a parser at :data:`USAGE_WIDTH` columns."""
    formatter = argparse.HelpFormatter(parser.prog, width=USAGE_WIDTH)
    formatter.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups)
    return formatter.format_help().strip()


def option_signature(action: argparse.Action) -> str:
    """What an ``.. option::`` entry shows: ``--jobs J``, ``-h, --help``, ``TARGET``."""
    formatter = argparse.HelpFormatter("relopush", width=USAGE_WIDTH)
    return formatter._format_action_invocation(action)


def help_text(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    """An argument's help with ``%(default)s`` and the like expanded, as ``--help`` prints it."""
    formatter = argparse.HelpFormatter(parser.prog, width=USAGE_WIDTH)
    return one_line(formatter._expand_help(action)) if action.help else ""


class CliDirective(GeneratedDirective):
    """``.. relopush-cli::``: one section per sub-command of ``relopush``, from its parser."""

    def lines(self) -> list[str]:
        """The top-level usage, then the commands, nested as they are on the command line."""
        from scripts.cli import build_parser

        parser = build_parser()
        out = [".. code-block:: text", "", *("   " + line for line in usage(parser).splitlines()), ""]
        out += [escape(parser.description or ""), ""]
        out += ["Every command also takes ``-h``, ``--help``, which prints what this page shows of it.", ""]
        out += list_table(["Command", "What it does"], self._summaries([], parser), (30, 70))
        for name, sub in subcommands(parser):
            out += self._command([name], sub, 0)
        return out

    def _summaries(self, path: list[str], parser: argparse.ArgumentParser) -> list[list[str]]:
        rows = []
        for name, _ in subcommands(parser):
            words = [*path, name]
            rows.append(
                [f":ref:`relopush {' '.join(words)} <cli-{'-'.join(words)}>`", escape(self._help_of(parser, name))]
            )
        return rows

    def _help_of(self, parser: argparse.ArgumentParser, name: str) -> str:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for choice in action._choices_actions:
                    if choice.dest == name:
                        return choice.help or ""
        return ""

    def _command(self, path: list[str], parser: argparse.ArgumentParser, level: int) -> list[str]:
        prog = "relopush " + " ".join(path)
        out = [f".. _cli-{'-'.join(path)}:", "", *heading(prog, level)]
        out += [".. code-block:: text", "", *("   " + line for line in usage(parser).splitlines()), ""]
        if parser.description:
            out += [escape(parser.description), ""]
        subs = subcommands(parser)
        if subs:
            out += list_table(["Command", "What it does"], self._summaries(path, parser), (30, 70))
        out += [f".. program:: {prog}", ""]
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction | argparse._HelpAction):
                continue  # the commands have sections of their own; every command takes -h, --help
            text = help_text(parser, action)
            if not text:
                logger.warning("%s: argument %s has no help", prog, option_signature(action))
            notes = []
            if action.required and action.option_strings:  # a positional argument is always required
                notes.append("required")
            if (
                action.option_strings
                and action.default not in (None, False, argparse.SUPPRESS)
                and "default" not in text
            ):
                notes.append(f"default {literal(action.default)}")
            note = f" ({'; '.join(notes)})" if notes else ""
            out += [f".. option:: {option_signature(action)}", "", f"   {escape(text)}{note}", ""]
        for name, sub in subs:
            out += self._command([*path, name], sub, level + 1)
        return out


# ------------------------------------------------------------------------------------------------ API


def public_modules(package: str, exclude: Sequence[str] = ()) -> list[str]:
    """The package and every module below it without a ``_`` name, sorted; ``exclude``: regular expressions."""
    root = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(root.__path__, package + "."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        if any(re.fullmatch(p, info.name) for p in exclude):
            continue
        names.append(info.name)
    return sorted(names)


class ApiDirective(GeneratedDirective):
    """``.. relopush-api:: PACKAGE``: one ``automodule`` section per public module (``:exclude:`` patterns)."""

    required_arguments = 1
    option_spec: ClassVar[dict[str, Any]] = {"exclude": lambda text: text.split()}

    def lines(self) -> list[str]:
        """A section per module: its name as the title, its members, their bases."""
        out: list[str] = []
        for name in public_modules(self.arguments[0], self.options.get("exclude", ())):
            out += heading(f"``{name}``", 0)
            # Members where they are defined (a package's re-exports would document them twice).
            out += [f".. automodule:: {name}", "   :members:", "   :show-inheritance:", "   :ignore-module-all:", ""]
        return out


# ------------------------------------------------------------------------------------------------ tutorials


class TestedAsDirective(SphinxDirective):
    """``.. tested-as::``: one ``OLD -> NEW`` a line, the replacements of the tutorial test, shown as a note."""

    has_content = True

    def run(self) -> list[nodes.Node]:
        """A note listing the replacements."""
        pairs = []
        for line in self.content:
            if not line.strip():
                continue
            old, arrow, new = line.partition(TESTED_AS_ARROW)
            if not arrow:
                logger.warning("tested-as: expected 'OLD%sNEW', got %r", TESTED_AS_ARROW, line,
                               location=self.get_location())  # fmt: skip
                continue
            pairs.append((old.strip(), new.strip()))
        note = nodes.note()
        intro = nodes.paragraph()
        intro += nodes.Text("Tested: ")
        intro += nodes.literal(text="tests/docs/test_tutorials.py")
        intro += nodes.Text(" runs the code of this page in order, with these replacements (in this order) so that "
                            "it takes seconds; the commands it does not run, which take minutes, it checks against "
                            "the command's parser:")  # fmt: skip
        note += intro
        items = nodes.bullet_list()
        for old, new in pairs:
            para = nodes.paragraph()
            para += nodes.literal(text=old)
            para += nodes.Text(" becomes ")
            para += nodes.literal(text=new)
            items += nodes.list_item("", para)
        note += items
        return [note]


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the directives and hooks."""
    app.add_directive("relopush-env", EnvDirective)
    app.add_directive("relopush-env-table", EnvTableDirective)
    app.add_directive("relopush-families", FamiliesDirective)
    app.add_directive("relopush-planners", PlannersDirective)
    app.add_directive("relopush-splits", SplitsDirective)
    app.add_directive("relopush-cli", CliDirective)
    app.add_directive("relopush-api", ApiDirective)
    app.add_directive("tested-as", TestedAsDirective)
    app.connect("autodoc-process-docstring", rubric_headings)
    app.connect("autodoc-skip-member", skip_function_fields)
    app.connect("autodoc-process-signature", readable_defaults)
    app.connect("doctree-read", unlink_builtins)
    app.connect("env-purge-doc", purge_doc)
    app.connect("env-merge-info", merge_info)
    app.connect("env-check-consistency", check_consistency)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
