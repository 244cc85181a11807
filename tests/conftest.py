"""Fixtures for every test: no test writes into the working tree, and every Ray a test starts is its own."""

import os
import secrets
import shutil
import tempfile
from pathlib import Path

import pytest

#: Ray's environment during the tests (set by pytest_configure, before any test module imports Ray).
_ray_folder: Path | None = None
_saved_env: dict[str, str | None] = {}


def pytest_configure(config: pytest.Config) -> None:
    """Keep every Ray the tests start (``ray.init``, ``ray start``) to a fresh folder and a token of its own.

    ``RAY_TMPDIR``: Ray's sessions, sockets and the address file of its last cluster go under a temporary folder
    (short: socket paths are limited to 107 bytes), so a test neither joins nor disturbs a Ray that anyone else
    runs on the machine (``ray.init()`` joins the cluster named in ``/tmp/ray/ray_current_cluster``) and writes
    nothing into the tree; ``RAY_ADDRESS`` is dropped for the same reason. ``RAY_AUTH_MODE=token`` with a token
    file in that folder: no test writes ``~/.ray/auth_token``, which a local ``ray.init()`` does when it finds no
    token and which then switches on token authentication for a later ``ray start --head`` (docs/guide/cluster.rst,
    How nodes authenticate).
    """
    global _ray_folder
    _ray_folder = Path(tempfile.mkdtemp(prefix="relopush-ray-"))
    token = _ray_folder / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    values = {
        "RAY_TMPDIR": str(_ray_folder),
        "RAY_AUTH_MODE": "token",
        "RAY_AUTH_TOKEN_PATH": str(token),
        "RAY_USAGE_STATS_ENABLED": "0",
        "RAY_ADDRESS": None,
    }
    for key, value in values.items():
        _saved_env[key] = os.environ.get(key)
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


def pytest_unconfigure(config: pytest.Config) -> None:
    for key, value in _saved_env.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    if _ray_folder is not None:
        shutil.rmtree(_ray_folder, ignore_errors=True)


@pytest.fixture(autouse=True)
def _work_in_tmp_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run every test in its own temporary folder, so that a relative output path lands under ``tmp_path``."""
    monkeypatch.chdir(tmp_path)
