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


# Drawing backends are imported inside relopush_env/render/ only: the world drawing, the charts, and the figure
# writer they share (a type-checking import of matplotlib's Figure counts too).
RENDER = "relopush_env/render"


@pytest.mark.parametrize(
    ("module", "homes"),
    [
        ("pymunk", ["relopush_env/sim.py"]),
        ("matplotlib", [f"{RENDER}/charts.py", f"{RENDER}/figures.py", f"{RENDER}/world.py"]),
        ("PIL", [f"{RENDER}/world.py"]),
        # Inside functions, the extras' packages (below).
        ("ray", ["agents/learning/rllib.py", "scripts/ray_backend.py"]),
    ],
)
def test_each_backend_is_imported_by_its_home_modules_only(module, homes):
    users = [str(p.relative_to(ROOT)) for pkg in PACKAGES for p in _modules(pkg) if module in {
        m.split(".")[0] for m in _imports(p)}]  # fmt: skip
    assert users == homes


def test_scenarios_import_no_physics_drawing_or_environments():
    # geometry <- scenario <- sim <- envs: the scenario package sits below the simulation, the drawing and the envs.
    forbidden = ("relopush_env.sim", "relopush_env.envs", "relopush_env.render", "pymunk", "gymnasium",
                 "matplotlib", "PIL")  # fmt: skip
    assert _offending("relopush_env/scenario", forbidden) == []


def test_drawing_imports_no_physics_or_environments():
    # The environments draw their frames with the render package; it draws the data it is given.
    assert _offending(RENDER, ("relopush_env.sim", "relopush_env.envs", "pymunk", "gymnasium")) == []


def test_charts_draw_nothing_of_the_world_and_the_palette_needs_no_backend():
    charts = _imports(ROOT / RENDER / "charts.py")
    assert not {m for m in charts if m.startswith(("relopush_env.scenario", "relopush_env.render.world"))}
    palette = _imports(ROOT / RENDER / "colours.py")
    assert palette <= {"__future__"}


def test_relopush_env_imports_the_scenario_and_render_modules_directly():
    # The package namespaces re-export their modules for users; a module importing one would depend on all of them.
    packages = {"relopush_env.scenario", "relopush_env.render"}
    bad = [f"{p.relative_to(ROOT)} imports {m}" for p in _modules("relopush_env") for m in _imports(p) if m in packages]
    assert bad == []


def _name(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


def _imports_on_load(path: Path) -> set[str]:
    """The modules a file imports when it is loaded: module-level statements, type-checking imports excluded."""
    out: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                out.add(node.module)
                out.update(f"{node.module}.{a.name}" for a in node.names)  # ``from package import module``
            elif isinstance(node, ast.Import):
                out.update(a.name for a in node.names)
            elif isinstance(node, ast.If):
                visit(node.orelse if "TYPE_CHECKING" in ast.unparse(node.test) else node.body + node.orelse)
            elif isinstance(node, ast.Try):
                visit(node.body + node.orelse + node.finalbody + [s for h in node.handlers for s in h.body])

    visit(ast.parse(path.read_text(encoding="utf-8")).body)
    return out


def test_relopush_env_has_no_import_cycles():
    """Loading any module of relopush_env never needs a module that is still loading (the lazy imports aside)."""
    paths = {_name(p): p for p in _modules("relopush_env")}
    deps: dict[str, set[str]] = {}
    for name, path in paths.items():
        # Importing a.b.c runs the packages a and a.b first; a module's own packages are already loading.
        needed = {".".join(m.split(".")[:k]) for m in _imports_on_load(path) for k in range(1, m.count(".") + 2)}
        deps[name] = {m for m in needed if m in paths and not name.startswith(m + ".") and m != name}
    state: dict[str, str] = {}

    def cycle_from(name: str, trail: list[str]) -> list[str]:
        state[name] = "loading"
        for dep in sorted(deps[name]):
            if state.get(dep) == "loading":
                return [*trail, name, dep]
            if dep not in state and (found := cycle_from(dep, [*trail, name])):
                return found
        state[name] = "done"
        return []

    assert [c for name in sorted(paths) if name not in state and (c := cycle_from(name, []))] == []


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


def test_importing_scenarios_and_drawing_loads_no_backend():
    """The environments import the render package for their frames; a backend loads only when something is drawn."""
    import subprocess
    import sys

    code = (
        "import sys, relopush_env.render, relopush_env.scenario\n"
        "print(sorted(m for m in ('matplotlib', 'PIL', 'pymunk', 'gymnasium', 'torch') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout == "[]\n"


def test_importing_the_ray_backend_and_the_rllib_adapter_loads_no_ray():
    import subprocess
    import sys

    code = "import sys, agents.learning.rllib, scripts.ray_backend; print('ray' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout == "False\n"
