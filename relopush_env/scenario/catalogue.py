"""The published benchmark families shipped with the package (DESIGN section 3.1).

Each family is a legacy instance file of ``relopush_env/data/benchmarks`` (with its provenance README) and the
setting its instances are planned in: the workspace (the file does not store it) and the robot of the
experiments. :func:`relopush_env.scenario.load_scenarios` reads them by name (``boss-8``, ``icra-4#3``).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from relopush_env.scenario.model import Workspace


@dataclass(frozen=True)
class Family:
    """A shipped benchmark family: a legacy instance file and the setting its instances are planned in.

    Attributes:
        name: Family name, e.g. ``boss-13``.
        file: The instance file, relative to the shipped ``data/benchmarks`` folder.
        workspace: Workspace of every instance.
        robot_spec: Robot configuration of the experiments.
        paper: Where the instances come from.
    """

    name: str
    file: str
    workspace: Workspace
    robot_spec: str
    paper: str

    @property
    def path(self) -> Path:
        """Absolute path of the instance file."""
        return benchmarks_dir() / self.file


#: 4.0 x 5.2 m: the workspace of the ReloPush-BOSS experiments.
BOSS_WORKSPACE = Workspace(0.0, 0.0, 4.0, 5.2)
#: 4.0 x 5.4 m: the map of the ReloPush (ICRA 2025) planner code.
ICRA_WORKSPACE = Workspace(0.0, 0.0, 4.0, 5.4)

_BOSS = "ReloPush-BOSS (RA-L 2026)"
_ICRA = "ReloPush (ICRA 2025)"
FAMILIES: dict[str, Family] = {
    f.name: f
    for f in (
        Family("icra-2", "icra/data_2o1r.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-3", "icra/data_3o_2.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-4", "icra/data_4o.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-5", "icra/data_5o.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-6", "icra/data_6o2.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-8", "icra/data_8o.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("boss-8", "boss/ReloPush-BOSS_8_objects.txt", BOSS_WORKSPACE, "mushr", _BOSS),
        Family("boss-10", "boss/ReloPush-BOSS_10_objects.txt", BOSS_WORKSPACE, "mushr", _BOSS),
        Family("boss-12", "boss/ReloPush-BOSS_12_objects.txt", BOSS_WORKSPACE, "mushr", _BOSS),
        Family("boss-13", "boss/ReloPush-BOSS_13_objects.txt", BOSS_WORKSPACE, "mushr", _BOSS),
    )
}


def benchmarks_dir() -> Path:
    """The shipped copy of the published benchmark instances (with its provenance README)."""
    return Path(str(resources.files("relopush_env").joinpath("data", "benchmarks")))
