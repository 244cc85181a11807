"""The tutorials run as written: every code block of each page, in order, with the page's tested-as replacements.

Python blocks run in one namespace per page (as in one session), shell blocks with the installed ``relopush``
(blocks of class ``parse-only``, which take minutes, only go through its parser), and a block with a file name as
its caption is written to that file. Each page runs in its own temporary folder.
"""

import os
import subprocess
import sys
from pathlib import Path
from unittest import mock

import pytest
from rst_pages import code_blocks, commands, substitutions, tutorials

from scripts.cli import build_parser

pytest.importorskip("sb3_contrib")

RELOPUSH = Path(sys.executable).with_name("relopush")
#: Longest a tutorial command may take, seconds (the slowest takes about a minute on a loaded 2-core machine).
COMMAND_TIMEOUT_S = 600


def replaced(code: str, replacements: list[tuple[str, str]]) -> str:
    for old, new in replacements:
        code = code.replace(old, new)
    return code


def run_command(argv: list[str], where: str) -> None:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run([str(RELOPUSH), *argv[1:]], capture_output=True, text=True, env=env,
                          timeout=COMMAND_TIMEOUT_S, check=False)  # fmt: skip
    assert done.returncode == 0, f"{where}: {' '.join(argv)} exited {done.returncode}:\n{done.stdout}{done.stderr}"


@pytest.mark.parametrize("page", tutorials(), ids=lambda p: p.stem)
def test_a_tutorial_runs_as_written(page: Path, tmp_path: Path) -> None:
    replacements = substitutions(page)
    namespace: dict[str, object] = {"__name__": f"tutorial_{page.stem.replace('-', '_')}"}
    ran = 0
    with mock.patch.dict(os.environ):  # what a page sets (MINARI_DATASETS_PATH) stays with it
        for block in code_blocks(page):
            code = replaced(block.code, replacements)
            if block.language == "python":
                exec(compile(code, block.where, "exec"), namespace)
            elif block.language == "sh":
                for argv in commands(code):
                    assert argv[0] == "relopush", f"{block.where}: a tutorial runs relopush commands only: {argv}"
                    if "parse-only" in block.classes:
                        build_parser().parse_args(argv[1:])
                    else:
                        run_command(argv, block.where)
            elif "caption" in block.options:
                (tmp_path / block.options["caption"]).write_text(code)
            else:
                continue
            ran += 1
    assert ran >= 3, f"{page.name}: only {ran} code blocks"
