"""Fixtures for every test: no test writes into the working tree."""

from pathlib import Path

import pytest


@pytest.fixture(autouse=True)
def _work_in_tmp_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run every test in its own temporary folder, so that a relative output path lands under ``tmp_path``."""
    monkeypatch.chdir(tmp_path)
