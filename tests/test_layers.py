"""The import rules of docs/design.md section 4, checked on the source of every module."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("relopush_env", "planner", "agents", "scripts")


def _imports(path: Path) -> set[str]:
    """Every module a file imports, at any depth (lazy imports inside functions included)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def _modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def _offending(package: str, forbidden: tuple[str, ...], allow: tuple[str, ...] = ()) -> list[str]:
    bad = []
    for path in _modules(package):
        rel = str(path.relative_to(ROOT))
        if rel in allow:
            continue
        for module in _imports(path):
            if any(module == f or module.startswith(f + ".") for f in forbidden):
                bad.append(f"{rel} imports {module}")
    return bad


def test_every_package_has_modules():
    for package in PACKAGES:
        assert _modules(package), package


def test_planner_imports_no_drawing_physics_learning_or_agents():
    forbidden = ("matplotlib", "PIL", "pymunk", "torch", "stable_baselines3", "sb3_contrib", "gymnasium",
                 "relopush_env.render", "relopush_env.sim", "relopush_env.envs", "agents", "scripts")  # fmt: skip
    assert _offending("planner", forbidden) == []


def test_motion_layer_imports_nothing_of_the_rearrangement_layer():
    bad = []
    for path in _modules("planner/motion"):
        for module in _imports(path):
            if module.startswith("planner") and not module.startswith("planner.motion"):
                bad.append(f"{path.name} imports {module}")
    assert bad == []


def test_relopush_env_imports_no_planner_agents_scripts_or_torch():
    assert _offending("relopush_env", ("planner", "agents", "scripts", "torch", "stable_baselines3")) == []


def test_agents_import_no_scripts():
    assert _offending("agents", ("scripts",)) == []


def _agents_imports(path: Path) -> set[str]:
    """The modules of ``agents`` a file imports (the package itself left out)."""
    return {m for m in _imports(path) if m.startswith("agents.")}


def test_agents_control_imports_nothing_else_of_agents():
    bad = [f"{p.relative_to(ROOT)} imports {m}" for p in _modules("agents/control") for m in _agents_imports(p)
           if not m.startswith("agents.control")]  # fmt: skip
    assert bad == []


def test_the_task_environment_and_the_demonstrations_import_only_control_of_agents():
    top = [ROOT / "agents" / "rearrange.py", ROOT / "agents" / "demos.py"]
    bad = [f"{p.name} imports {m}" for p in top for m in _agents_imports(p) if not m.startswith("agents.control")]
    assert bad == []


def test_agents_learning_imports_no_evaluation():
    assert _offending("agents/learning", ("agents.evaluation",)) == []


@pytest.mark.parametrize(
    ("module", "home"),
    [("pymunk", "relopush_env/sim.py"), ("matplotlib", "relopush_env/render.py"), ("PIL", "relopush_env/render.py")],
)
def test_one_module_touches_each_backend(module, home):
    users = [str(p.relative_to(ROOT)) for pkg in PACKAGES for p in _modules(pkg) if module in {
        m.split(".")[0] for m in _imports(p)}]  # fmt: skip
    assert users == [home]


def test_importing_the_planner_loads_no_gymnasium_and_relopush_env_still_registers():
    """The planner runs without Gymnasium; ``import relopush_env`` still registers the ids, before or after it."""
    import subprocess
    import sys

    modules = sorted(
        ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__") for p in _modules("planner")
    )
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        "heavy = sorted(m for m in ('gymnasium', 'pymunk', 'torch', 'matplotlib') if m in sys.modules)\n"
        "import relopush_env\n"
        "before = 'gymnasium' in sys.modules\n"
        "import gymnasium\n"
        "print(heavy, before, 'relopush/Push-v0' in gymnasium.envs.registry)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.split() == ["[]", "False", "True"]
    late = "import gymnasium, relopush_env; print('relopush/Rearrange-v0' in gymnasium.envs.registry)"
    assert subprocess.run([sys.executable, "-c", late], capture_output=True, text=True, check=True).stdout == "True\n"
