"""Every page's code names what exists: Python blocks compile and their imports resolve, and every ``relopush``
command of a shell block (README included) goes through the real parser. The tutorials also run
(test_tutorials.py); the other pages' examples are checked here without running, some of them take minutes.
"""

import ast
import importlib
from pathlib import Path

import pytest
from rst_pages import README, ROOT, code_blocks, commands, pages, substitutions, tutorials

from scripts.cli import build_parser

PAGES = [*pages(), README]


def page_id(page: Path) -> str:
    return str(page.relative_to(ROOT))


def imported_names(tree: ast.AST) -> list[tuple[str, str | None]]:
    """(module, name) of every import: ``name`` is None for ``import module``."""
    found: list[tuple[str, str | None]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, None) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            found += [(node.module, alias.name) for alias in node.names]
    return found


@pytest.mark.parametrize("page", PAGES, ids=page_id)
def test_python_blocks_compile_and_import_what_exists(page: Path) -> None:
    for block in code_blocks(page):
        if block.language != "python":
            continue
        tree = compile(block.code, block.where, "exec", flags=ast.PyCF_ONLY_AST)
        for module, name in imported_names(tree):
            imported = importlib.import_module(module)
            if name is not None and not hasattr(imported, name):
                importlib.import_module(f"{module}.{name}")  # a submodule, or an error naming what is missing


@pytest.mark.parametrize("page", PAGES, ids=page_id)
def test_relopush_commands_parse(page: Path) -> None:
    for block in code_blocks(page):
        if block.language != "sh":
            continue
        for argv in commands(block.code):
            words = [Path(argv[0]).name, *argv[1:]]
            if words[0] != "relopush":
                continue  # make, pip, ray: not ours to check
            try:
                build_parser().parse_args(words[1:])
            except SystemExit as exc:
                pytest.fail(f"{block.where}: {' '.join(argv)}: refused by the parser (exit {exc.code})")


@pytest.mark.parametrize("page", tutorials(), ids=page_id)
def test_every_tested_as_replacement_applies(page: Path) -> None:
    code = "".join(block.code for block in code_blocks(page))
    for old, new in substitutions(page):
        assert old in code, f"{page.name}: tested-as {old!r} -> {new!r} replaces nothing"
