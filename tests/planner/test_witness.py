"""Witnessed instances: generated with the planner's motion model, rebuilt from their compact pushes, validated."""

import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import assert_valid, data_scenario

from planner.plans import PushStep
from planner.witness import WITNESS, generate_witnessed, witness_plan, witness_push_length
from relopush_env.certificate import certify_unsolvable
from relopush_env.errors import ScenarioError
from relopush_env.families import FamilyConfig, load_family
from relopush_env.witnessed import (
    WitnessConfig,
    WitnessedInstance,
    WitnessPush,
    encode_instance,
    family_stats,
    read_witnessed,
    write_witnessed,
)

#: A tiny witnessed family: five or six boxes in the BOSS room, square and rectangular, many second moves.
TINY = FamilyConfig(
    "dense-tiny", "evaluation", 4242, 3, (5, 6), ((4.0, 5.2),), ((0.15, 0.15), (0.28, 0.14)),
    witness=WitnessConfig(twice=0.4),
)  # fmt: skip


@pytest.fixture(scope="module")
def generated():
    return [generate_witnessed(TINY, i) for i in range(2)]


def test_every_witness_is_a_valid_plan_of_its_instance(generated):
    for made in generated:
        sc = made.instance.scenario
        assert sc.is_valid
        assert made.plan.planner == WITNESS
        assert made.plan.scenario == sc.name
        assert_valid(sc, made.plan)
        assert certify_unsolvable(sc) == ()  # a solvable instance is never certified (soundness)


def test_every_box_moves_some_twice_and_some_pushes_need_an_earlier_move(generated):
    settings = TINY.witness
    for made in generated:
        inst = made.instance
        assert min(inst.moves) >= 1
        assert max(inst.moves) >= 2
        assert inst.n_enabled >= settings.min_enabled
        sc = inst.scenario
        for box, goal in zip(sc.objects, sc.goals, strict=True):
            assert math.dist(box.pose[:2], goal.pose[:2]) >= settings.min_displacement - 1e-6


def test_each_boxs_last_push_delivers_it_and_earlier_ones_prerelocate(generated):
    for made in generated:
        pushes = [s for s in made.plan.steps if isinstance(s, PushStep)]
        assert len(pushes) == len(made.instance.pushes)
        for k, step in enumerate(pushes):
            later = [s.object for s in pushes[k + 1 :]]
            assert step.role == ("prerelocation" if step.object in later else "delivery")
        # Steps alternate: the approach transit, then its push.
        assert [s.kind for s in made.plan.steps] == ["transit", "push"] * len(pushes)


def test_generation_is_deterministic_in_seed_and_index(generated):
    again = generate_witnessed(TINY, 1)
    first = encode_instance(generated[1].instance)
    second = encode_instance(again.instance)
    first.pop("seconds")
    second.pop("seconds")
    assert first == second
    assert encode_instance(generated[0].instance)["boxes"] != second["boxes"]


def test_the_rebuilt_witness_is_the_generated_plan(generated):
    for made in generated:
        replay = witness_plan(made.instance)
        assert replay.enabled == tuple(p.enabled for p in made.instance.pushes)
        assert len(replay.plan.steps) == len(made.plan.steps)
        for a, b in zip(replay.plan.steps, made.plan.steps, strict=True):
            assert a.kind == b.kind
            assert np.array_equal(a.path, b.path)


def test_the_pushing_length_without_transits_is_the_witness_plans(generated):
    for made in generated:
        # The plan measures its sampled paths (arc by arc), the replay sums the Dubins lengths: equal to rounding.
        assert witness_push_length(made.instance) == pytest.approx(made.plan.metrics.push_length_m, rel=1e-6)


def test_the_family_file_round_trips_and_holds_little(tmp_path, generated):
    instances = [g.instance for g in generated]
    path = write_witnessed(tmp_path / "tiny.json.gz", TINY.name, TINY.generation_digest(), instances)
    assert path.stat().st_size < 3000 * len(instances)
    data = read_witnessed(path, TINY.name, TINY.robot_spec)
    assert data.settings == TINY.generation_digest()
    assert data.stats == family_stats(instances)
    for back, inst in zip(data.instances, instances, strict=True):
        assert back.scenario.name == inst.scenario.name
        assert back.pushes == inst.pushes
        # Starts and push targets are drawn rounded, so the file holds them exactly; goals keep 1 um.
        assert back.scenario.box_poses().tolist() == inst.scenario.box_poses().tolist()
        assert np.abs(back.scenario.goal_poses() - inst.scenario.goal_poses()).max() <= 5e-7
        assert_valid(back.scenario, witness_plan(back).plan)
    again = tmp_path / "again.json.gz"
    write_witnessed(again, TINY.name, TINY.generation_digest(), instances)
    assert again.read_bytes() == path.read_bytes()


def test_family_files_of_other_families_or_formats_are_refused(tmp_path, generated):
    path = write_witnessed(tmp_path / "tiny.json.gz", TINY.name, "digest", [generated[0].instance])
    with pytest.raises(ScenarioError, match="holds family 'dense-tiny', not 'dense-20'"):
        read_witnessed(path, "dense-20", "mushr")
    (tmp_path / "plain.json.gz").write_text("{}")
    with pytest.raises(ScenarioError, match="cannot read a gzip file"):
        read_witnessed(tmp_path / "plain.json.gz", TINY.name, "mushr")
    with pytest.raises(ScenarioError, match="no such file"):
        read_witnessed(tmp_path / "none.json.gz", TINY.name, "mushr")


def test_a_push_through_a_vacated_place_is_marked_enabled():
    # b1 is pushed 1 m up out of the way; b2 is then pushed 1.6 m right, through the place b1 left.
    sc = data_scenario("witness_pair")
    pushes = (
        WitnessPush(0, 1, 2.0, 3.0, math.pi / 2, False),
        WitnessPush(1, 0, 2.6, 2.0, 0.0, True),
    )
    replay = witness_plan(WitnessedInstance(sc, pushes, 0, 0.0))
    assert replay.enabled == (False, True)
    assert_valid(sc, replay.plan)
    assert replay.plan.metrics.push_length_m == pytest.approx(2.6, abs=1e-6)
    # In the other order b2 is pushed into b1, which leaves the robot no way to b1 afterwards.
    with pytest.raises(ScenarioError, match=r"^witness-pair: witness push 1 \(b1\): transit .* failed"):
        witness_plan(WitnessedInstance(sc, pushes[::-1], 0, 0.0))


def test_generation_refuses_a_drawn_family_and_an_index_outside():
    with pytest.raises(ScenarioError, match="not a witnessed family"):
        generate_witnessed(replace(TINY, witness=None), 0)
    with pytest.raises(ScenarioError, match="no instance #3"):
        generate_witnessed(TINY, 3)


@pytest.mark.parametrize("target", ["dense-16#0", "dense-24#0"])
def test_a_shipped_witness_rebuilds_into_a_valid_plan(target):
    name, index = target.split("#")
    inst = load_family(name).witnessed(int(index))
    replay = witness_plan(inst)
    assert_valid(inst.scenario, replay.plan)
    assert replay.enabled == tuple(p.enabled for p in inst.pushes)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["dense-16", "dense-20", "dense-24", "dense-train"])
def test_the_shipped_instances_are_what_the_generator_makes(name):
    family = load_family(name)
    for index in (0, family.size - 1):
        made = encode_instance(generate_witnessed(family, index).instance)
        shipped = encode_instance(family.witnessed(index))
        made.pop("seconds")
        shipped.pop("seconds")
        assert made == shipped, f"{name}#{index}: regenerate with `relopush families generate {name}`"
