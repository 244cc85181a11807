"""The code blocks of the documentation's pages (``docs/*.rst`` and the README), for the tests that run or check them.

A page's blocks are its ``.. code-block:: LANGUAGE`` directives (the README's fenced blocks), in page order, with
their options (``:caption: tiny.yaml``, ``:class: parse-only``). A tutorial's ``.. tested-as::`` directive lists
the replacements, one ``OLD -> NEW`` a line, with which the tests run its code (docs/_ext/relopush_docs.py shows
them to the reader).
"""

import re
import shlex
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
#: The separator of a ``tested-as`` line (as docs/_ext/relopush_docs.py reads it).
ARROW = " -> "

_DIRECTIVE = re.compile(r"^(?P<indent>\s*)\.\. (?P<name>code-block|tested-as)::\s*(?P<arg>\S*)\s*$")
_OPTION = re.compile(r"^\s+:(?P<key>[\w-]+):\s*(?P<value>.*)$")
_FENCE = re.compile(r"^(?P<indent>\s*)```(?P<language>\w*)\s*$")


@dataclass(frozen=True)
class Block:
    """One code block of a page.

    Attributes:
        page: The page file.
        line: Line number of its directive (or fence), from 1.
        language: Its language (``python``, ``sh``, ``yaml``, ...).
        code: Its text, dedented.
        options: Its directive options.
    """

    page: Path
    line: int
    language: str
    code: str
    options: dict[str, str] = field(default_factory=dict)

    @property
    def where(self) -> str:
        """``docs/page.rst:LINE``, for messages and tracebacks."""
        return f"{self.page.relative_to(ROOT)}:{self.line}"

    @property
    def classes(self) -> set[str]:
        """The block's ``:class:`` names."""
        return set(self.options.get("class", "").split())


def pages() -> list[Path]:
    """Every page of the site (the build folder left out)."""
    return sorted(p for p in DOCS.rglob("*.rst") if "_build" not in p.relative_to(DOCS).parts)


def tutorials() -> list[Path]:
    """The tutorial pages."""
    return [p for p in pages() if p.parent.name == "tutorials" and p.name != "index.rst"]


def _directive_body(lines: list[str], start: int, indent: int) -> tuple[dict[str, str], list[str]]:
    """The options and the body of the directive whose line is ``start``: the lines indented below it."""
    options: dict[str, str] = {}
    i = start + 1
    while i < len(lines) and (m := _OPTION.match(lines[i])) and len(lines[i]) - len(lines[i].lstrip()) > indent:
        options[m.group("key")] = m.group("value").strip()
        i += 1
    body = []
    while i < len(lines) and (not lines[i].strip() or len(lines[i]) - len(lines[i].lstrip()) > indent):
        body.append(lines[i])
        i += 1
    return options, body


def code_blocks(page: Path) -> list[Block]:
    """The code blocks of a reST page, or of the README's fences, in page order."""
    lines = page.read_text(encoding="utf-8").splitlines()
    blocks = []
    if page.suffix == ".md":
        i = 0
        while i < len(lines):
            fence = _FENCE.match(lines[i])
            if fence and fence.group("language"):
                end = next(j for j in range(i + 1, len(lines)) if lines[j].strip() == "```")
                code = textwrap.dedent("\n".join(lines[i + 1 : end]))
                blocks.append(Block(page, i + 1, fence.group("language"), code))
                i = end
            i += 1
        return blocks
    for i, line in enumerate(lines):
        m = _DIRECTIVE.match(line)
        if m and m.group("name") == "code-block":
            options, body = _directive_body(lines, i, len(m.group("indent")))
            code = textwrap.dedent("\n".join(body)).strip("\n") + "\n"
            blocks.append(Block(page, i + 1, m.group("arg"), code, options))
    return blocks


def substitutions(page: Path) -> list[tuple[str, str]]:
    """The ``tested-as`` replacements of a page, in order (none when it has no such directive)."""
    lines = page.read_text(encoding="utf-8").splitlines()
    pairs = []
    for i, line in enumerate(lines):
        m = _DIRECTIVE.match(line)
        if m and m.group("name") == "tested-as":
            for entry in _directive_body(lines, i, len(m.group("indent")))[1]:
                if entry.strip():
                    old, _, new = entry.strip().partition(ARROW)
                    pairs.append((old.strip(), new.strip()))
    return pairs


def commands(code: str) -> list[list[str]]:
    """The commands of a shell block: continuation lines joined, comments and blank lines left out.

    A ``#`` starts a comment at the start of a word only, as in a shell: ``boss-8#0`` is one word.
    """
    joined = re.sub(r"\\\n", " ", code)
    words = [shlex.split(re.sub(r"(^|\s)#.*$", "", line)) for line in joined.splitlines()]
    return [w for w in words if w]
