from dataclasses import replace

import numpy as np
import pytest

from relopush_env.certificate import certify_unsolvable
from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.families import FamilyConfig, family_names, load_family, shipped_witnessed, witness_of
from relopush_env.geometry import Pose
from relopush_env.scenario import load_scenario, load_scenarios
from relopush_env.witnessed import family_stats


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


WITNESSED = ("dense-16", "dense-20", "dense-24", "dense-train")


@pytest.mark.parametrize("name", WITNESSED)
def test_witnessed_families_hold_what_they_promise(name):
    family = load_family(name)
    data = shipped_witnessed(family)
    settings = family.witness
    assert family.is_witnessed
    assert settings is not None
    assert len(data.instances) == family.size
    assert data.stats == family_stats(data.instances)
    for inst in data.instances:
        sc = inst.scenario
        assert sc.is_valid, sc.name
        assert family.n_boxes[0] <= len(sc.objects) <= family.n_boxes[1]
        assert (sc.workspace.width, sc.workspace.height) in family.rooms
        assert min(inst.moves) >= 1  # every box is pushed ...
        assert max(inst.moves) >= 2  # ... some twice ...
        assert inst.n_enabled >= settings.min_enabled  # ... and some pushes need another box moved first
        away = np.hypot(*(sc.goal_poses()[:, :2] - sc.box_poses()[:, :2]).T)
        assert away.min() >= settings.min_displacement - 1e-6
    stats = data.stats
    assert 0.0 < stats["rectangular_boxes"] < 1.0  # square and rectangular boxes
    for width, height in family.rooms:  # rooms from 4 x 5.2 m to 6 x 6 m
        assert min(width, height) >= 4.0
        assert max(width, height) <= 6.0
        assert width * height >= 4.0 * 5.2


def test_a_witnessed_instance_loads_by_name_with_its_witness():
    sc = load_scenario("dense-20#3")
    family = load_family("dense-20")
    assert sc.name == "dense-20#3"
    assert sc.to_json() == family.instance(3).to_json() == load_scenarios("dense-20#2:5")[1].to_json()
    found = witness_of(sc)
    assert found is family.witnessed(3)
    assert witness_of(load_scenario("gen-eval-20#3")) is None
    assert witness_of(replace(sc, robot=replace(sc.robot, pose=Pose(1.0, 1.0, 0.0)))) is None  # not the shipped one
    with pytest.raises(ScenarioError, match="not a witnessed family"):
        load_family("gen-eval-20").witnessed(0)


def test_a_shipped_file_of_other_settings_or_size_is_refused():
    family = load_family("dense-16")
    with pytest.raises(ScenarioError, match=r"made with other settings than configs/families/dense-16\.yaml"):
        shipped_witnessed(replace(family, seed=family.seed + 1))
    with pytest.raises(ScenarioError, match="holds 100 instances, the family has 7"):
        shipped_witnessed(replace(family, size=7))
    with pytest.raises(ScenarioError, match="no shipped instances"):
        shipped_witnessed(replace(family, name="dense-none"))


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
