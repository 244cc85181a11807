"""Reading input files: text, JSON and YAML, every failure one line naming the file.

Scenarios, plans and configurations are read through these functions, so that whatever a file holds (bytes that
are not UTF-8, brackets nested 100,000 deep, a 5,000-digit number, a syntax error) the user gets one line naming the
file and the problem, never a traceback. YAML is read with PyYAML's safe loader plus one rule of YAML 1.2: ``1e9``
and ``1.0e9`` are numbers (YAML 1.1, which PyYAML implements, reads them as strings: its floats need a dot and a
signed exponent, ``1.0e+9``).
"""

from __future__ import annotations

import json
import re
import stat
from pathlib import Path
from typing import Any

import yaml

from relopush_env.errors import RelopushError

#: A plain scalar YAML 1.2 reads as a float and YAML 1.1 as a string: an exponent without a dot or its sign.
_FLOAT_12 = re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)[eE][-+]?[0-9]+$")


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads the YAML 1.2 floats of :data:`_FLOAT_12` as numbers."""


# Appended after the YAML 1.1 resolvers, so that integers ("1") and 1.1 floats ("1.5") resolve as before.
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+.0123456789"))


def read_text(path: str | Path, error: type[RelopushError] = RelopushError) -> str:
    """The UTF-8 text of a regular file.

    Args:
        path: The file.
        error: The exception class raised (``ScenarioError``, ``PlanError``, ``ConfigError``).

    Raises:
        error: ``"<path>: <problem>"``: no such file, not a regular file (a folder, a FIFO: reading one would
            wait forever), unreadable, or not UTF-8 (naming the first bad byte and its position).
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        raise error(f"{p}: no such file") from None
    except OSError as exc:
        raise error(f"{p}: cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(mode):
        raise error(f"{p}: is a folder, not a file")
    if not stat.S_ISREG(mode):
        raise error(f"{p}: is not a regular file (a device, FIFO or socket)")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise error(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not UTF-8 text: byte 0x{data[exc.start]:02x} at position {exc.start}") from None


def parse_json(text: str, where: str, error: type[RelopushError] = RelopushError) -> Any:
    """Parse JSON text.

    Raises:
        error: ``"<where>: invalid JSON ..."``: a syntax error (with line and column), nesting too deep for the
            parser, or an integer too long to convert.
    """
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{where}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise error(f"{where}: invalid JSON: lists or mappings nested too deeply") from None
    except ValueError:
        # Python refuses to convert integers of more than sys.get_int_max_str_digits() digits.
        raise error(f"{where}: invalid JSON: a number has too many digits") from None


def parse_yaml(text: str, where: str, error: type[RelopushError] = RelopushError) -> Any:
    """Parse YAML text (the safe loader, with YAML 1.2 exponent floats; module docstring).

    Raises:
        error: ``"<where>: invalid YAML ..."``: a syntax error (with line and column), nesting too deep for the
            parser, or an integer too long to convert.
    """
    try:
        return yaml.load(text, Loader=_Loader)  # a subclass of the safe loader: no arbitrary objects
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise error(f"{where}: invalid YAML{at}: {problem}") from None
    except RecursionError:
        raise error(f"{where}: invalid YAML: lists or mappings nested too deeply") from None
    except ValueError:
        raise error(f"{where}: invalid YAML: a number has too many digits") from None
