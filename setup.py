"""Package discovery (the rest of the metadata is in pyproject.toml).

The four code packages and every subpackage under them are found, never listed; the top-level ``configs/``
folder ships as the package ``relopush_configs`` (a generic name such as ``configs`` would clash in
site-packages). ``tests/test_packaging.py`` builds the wheel and checks that it holds every package and data file.
"""

from setuptools import find_packages, setup

TOP_LEVEL = ("relopush_env", "planner", "agents", "scripts")

setup(
    packages=[*find_packages(include=[p for top in TOP_LEVEL for p in (top, f"{top}.*")]), "relopush_configs"],
    package_dir={"relopush_configs": "configs"},
)
