from dataclasses import replace

import pytest

from relopush_env.certificate import certify_unsolvable
from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.families import FamilyConfig, family_names, load_family
from relopush_env.scenario import load_scenario, load_scenarios


def test_shipped_families_load_with_unique_seeds_and_both_purposes():
    families = [load_family(n) for n in family_names()]
    assert {f.purpose for f in families} == {"training", "evaluation"}
    seeds = [f.seed for f in families]
    assert len(set(seeds)) == len(seeds)  # no evaluation instance can be drawn by a training family


@pytest.mark.parametrize("name", ["gen-train", "gen-eval-8", "gen-eval-20"])
def test_an_instance_is_fixed_by_its_family_and_index(name):
    one = load_scenario(f"{name}#3")
    again = load_scenarios(f"{name}#0:5")[3]
    assert one.to_json() == again.to_json()
    assert one.name == f"{name}#3"
    assert one.is_valid
    family = load_family(name)
    assert family.n_boxes[0] <= len(one.objects) <= family.n_boxes[1]
    assert (one.workspace.width, one.workspace.height) in family.rooms


def test_training_draws_vary_rooms_box_sizes_and_counts():
    scs = load_scenarios("gen-train#0:40")
    assert len({(s.workspace.width, s.workspace.height) for s in scs}) > 2
    assert len({s.objects[0].size for s in scs}) > 2
    assert any(not s.objects[0].is_square for s in scs)
    assert len({len(s.objects) for s in scs}) > 5


def test_index_outside_the_family_is_an_error():
    with pytest.raises(ScenarioError, match="no instance #1000"):
        load_scenario("gen-eval-8#1000")


def test_selections_never_wrap_and_never_name_nothing():
    family = load_family("gen-eval-8")
    with pytest.raises(ScenarioError, match=r"^gen-eval-8#-1: no instance #-1 \(there are 1000, #0 to #999\)$"):
        family.instances(-1)
    with pytest.raises(ScenarioError, match=r"^gen-eval-8#5:2: the selection would name no instance"):
        family.instances(slice(5, 2))
    with pytest.raises(ScenarioError, match=r"^gen-eval-8#-2:: instance numbers count from 0"):
        family.instances(slice(-2, None))
    assert [s.name for s in family.instances(slice(None, 2))] == ["gen-eval-8#0", "gen-eval-8#1"]


def test_family_settings_are_checked():
    with pytest.raises(ConfigError, match=r"n_boxes\[1\] must be an integer >= 5, got 4"):
        FamilyConfig("f", "training", 1, 10, (5, 4), ((4.0, 5.0),))
    with pytest.raises(ConfigError, match="at least one size"):
        FamilyConfig("f", "training", 1, 10, (1, 4), ())


def test_evaluation_families_replace_the_draws_the_certificate_rejects():
    # In a room 0.9 m wide a box turned about 45 degrees leaves the robot no contact pose: some draws are unsolvable.
    narrow = FamilyConfig("narrow", "evaluation", 5, 40, (1, 2), ((0.9, 4.0),), start_margin=0.1, goals="inside")
    rejected = [i for i in range(40) if certify_unsolvable(narrow.first_placement(i))]
    assert rejected
    for i in rejected:
        kept = narrow.instance(i)
        assert certify_unsolvable(kept) == ()
        assert kept.name == f"narrow#{i}"
        assert kept.to_json() == narrow.instance(i).to_json()  # deterministic
    training = replace(narrow, purpose="training")
    assert training.instance(rejected[0]).to_json() == narrow.first_placement(rejected[0]).to_json()
    kept = [i for i in range(40) if i not in rejected]
    assert all(narrow.instance(i).to_json() == narrow.first_placement(i).to_json() for i in kept[:5])


@pytest.mark.parametrize("name", ["gen-eval-6", "gen-eval-20"])
def test_drawn_evaluation_instances_the_certificate_accepts_are_unchanged(name):
    family = load_family(name)
    for i in range(20):
        assert family.instance(i).to_json() == family.first_placement(i).to_json()
