import pytest

from relopush_env.scenario import (
    BOSS_WORKSPACE,
    FAMILIES,
    ICRA_WORKSPACE,
    benchmarks_dir,
    load_scenario,
    load_scenarios,
)


def test_families_ship_with_provenance():
    assert set(FAMILIES) == {
        "icra-2", "icra-3", "icra-4", "icra-5", "icra-6", "icra-8", "boss-8", "boss-10", "boss-12", "boss-13",
    }  # fmt: skip
    assert (benchmarks_dir() / "README.md").is_file()
    assert (benchmarks_dir() / "reference" / "results.csv").is_file()
    for fam in FAMILIES.values():
        assert fam.path.is_file(), fam.path


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_every_family_loads_100_instances(name):
    scenarios = load_scenarios(name)
    assert len(scenarios) == 100
    n = int(name.split("-")[1])
    fam = FAMILIES[name]
    for i, sc in enumerate(scenarios):
        assert sc.name == f"{name}#{i}"
        assert len(sc.objects) == n
        assert sc.workspace == fam.workspace
        assert sc.robot.spec == fam.robot_spec


def test_boss_families_are_valid_and_icra2_goals_stick_out():
    for name in ("boss-8", "boss-10", "boss-12", "boss-13"):
        assert all(sc.is_valid for sc in load_scenarios(name)), name
    probs = load_scenario("icra-2#0").problems()
    assert probs
    assert all("partly outside the workspace" in p for p in probs)
    assert load_scenarios("icra-8")[0].workspace == ICRA_WORKSPACE


def test_boss_instance_matches_file():
    sc = load_scenario("boss-8#0")
    assert sc.robot.pose == (0.5, 0.4, 0.0)
    assert sc.box("b1").pose == pytest.approx((1.0649958772587855, 2.6380284931979907, -0.005679566176883505))
    assert sc.goal_of("b1").pose == pytest.approx((0.6303310089360937, 2.952404971240815, 0.849213528561515))
    assert sc.workspace == BOSS_WORKSPACE
