"""The wheel a plain ``pip install .`` builds holds every package, module and data file of the source tree."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Source folder -> the package it installs as (pyproject.toml and setup.py).
SHIPPED = {"relopush_env": "relopush_env", "planner": "planner", "agents": "agents", "scripts": "scripts",
           "configs": "relopush_configs"}  # fmt: skip


def _tracked() -> list[str]:
    """Files of the source tree: git's list in a clone, else every file but caches."""
    if (ROOT / ".git").exists():
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        return out.split()
    return [str(p.relative_to(ROOT)) for p in ROOT.rglob("*") if p.is_file() and "__pycache__" not in p.parts]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> zipfile.ZipFile:
    # Built from a copy, so that the build folders never appear in the working tree.
    src = tmp_path_factory.mktemp("src")
    for rel in _tracked():
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, src / rel)
    dist = tmp_path_factory.mktemp("dist")
    cmd = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(dist), str(src)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    (path,) = dist.glob("relopush-*.whl")
    return zipfile.ZipFile(path)


def test_the_wheel_holds_every_file_of_the_packages(wheel):
    names = set(wheel.namelist())
    expected = set()
    for rel in _tracked():
        top, _, rest = rel.partition("/")
        if top in SHIPPED and rest:
            expected.add(f"{SHIPPED[top]}/{rest}")
    assert len(expected) > 100
    assert sorted(expected - names) == []


def test_every_package_folder_is_a_package_of_the_wheel(wheel):
    names = set(wheel.namelist())
    folders = {str(Path(rel).parent) for rel in _tracked() if rel.endswith(".py") and rel.split("/")[0] in SHIPPED}
    for folder in sorted(folders):
        top, _, rest = folder.partition("/")
        assert f"{SHIPPED[top]}/{rest + '/' if rest else ''}__init__.py" in names, folder
    # Nothing outside the packages (the tests, the CI, the docs) is installed.
    assert {n.split("/")[0] for n in names} == {*SHIPPED.values(), "relopush-0.1.0.dist-info"}


def test_the_wheel_declares_the_command(wheel):
    entry_points = wheel.read("relopush-0.1.0.dist-info/entry_points.txt").decode()
    assert "relopush = scripts.cli:main" in entry_points
