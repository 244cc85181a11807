"""The evaluation splits: shipped ones load, hold at least 100 unseen rooms or held-out seeds; bad ones are refused."""

import pytest

from agents.demos import EVAL_SEEDS_FROM
from agents.evaluation.splits import HELD_OUT_SEEDS_FROM, LEVEL_ENVS, load_split, split_names
from agents.learning.rl import SacHerConfig
from relopush_env.errors import ConfigError
from relopush_env.families import family_names, load_family
from relopush_env.scenario import load_scenarios

#: The task-level splits of the protocol and their box counts.
TASK_SPLITS = {"rooms-6-8": (6, 8), "rooms-10-12": (10, 12), "rooms-14-16": (14, 16), "rooms-8-mixed": (8, 8),
               "dense-16": (16, 16), "dense-20": (20, 20), "dense-24": (24, 24)}  # fmt: skip


@pytest.fixture(scope="module")
def rooms():
    return {name: load_split(name).instances() for name in TASK_SPLITS}


def test_the_protocol_splits_are_shipped():
    assert set(split_names()) >= {*TASK_SPLITS, "push-one"}
    for name in split_names():
        split = load_split(name)
        assert split.name == name
        assert split.env == LEVEL_ENVS[split.level]
        assert split.description


def test_task_splits_hold_100_rooms_of_their_box_counts(rooms):
    for name, (least, most) in TASK_SPLITS.items():
        found = rooms[name]
        assert len(found) >= 100
        assert len({s.name for s in found}) == len(found)
        assert {len(s.objects) for s in found} == set(range(least, most + 1))
        assert all(s.is_valid for s in found)


def test_task_splits_draw_from_evaluation_families_whose_seeds_no_training_family_uses(rooms):
    training_seeds = {f.seed for f in map(load_family, family_names()) if f.purpose == "training"}
    for name in TASK_SPLITS:
        for target in load_split(name).targets:
            family = load_family(target.split("#", 1)[0])
            assert family.purpose == "evaluation"
            # Instance i of a family is drawn from default_rng([seed, i, draw]): another seed, other draws.
            assert family.seed not in training_seeds
    # And indeed no split room is a room of the task-level policies' training pool.
    pool = {s.digest() for s in load_scenarios("gen-train-6-8#0:200")}
    assert not pool & {s.digest() for found in rooms.values() for s in found}


def test_the_task_splits_are_disjoint(rooms):
    names = [s.name for found in rooms.values() for s in found]
    assert len(set(names)) == len(names)


def test_the_low_level_split_is_500_held_out_seeds():
    split = load_split("push-one")
    seeds = split.episode_seeds()
    assert seeds == tuple(range(2_000_000, 2_000_500))
    assert HELD_OUT_SEEDS_FROM >= EVAL_SEEDS_FROM  # never a demonstration's seed
    sac = SacHerConfig()
    assert sac.eval_seed + 100_000 <= HELD_OUT_SEEDS_FROM  # nor one a training curve evaluates on
    with pytest.raises(ConfigError, match="low-level split of episode seeds, not of rooms"):
        split.instances()
    with pytest.raises(ConfigError, match="task-level split of rooms, not of episode seeds"):
        load_split("rooms-6-8").episode_seeds()


def _write(tmp_path, text):
    path = tmp_path / "split.yaml"
    path.write_text(text)
    return str(path)


def test_a_split_file_loads_and_bad_ones_are_named(tmp_path):
    ok = load_split(_write(tmp_path, "name: mine\nlevel: task\ndescription: d\ntargets: [gen-eval-8#0:3]\n"))
    assert [s.name for s in ok.instances()] == ["gen-eval-8#0", "gen-eval-8#1", "gen-eval-8#2"]
    cases = [
        ("name: t\nlevel: task\ndescription: d\ntargets: [gen-train#0:5]\n",
         "split 't': target 'gen-train#0:5' is of the training family 'gen-train'"),
        ("name: t\nlevel: task\ndescription: d\n", "a task-level split lists targets and no seeds"),
        ("name: t\nlevel: low\ndescription: d\n", "a low-level split has seeds and no targets"),
        ("name: t\nlevel: low\ndescription: d\nseeds: {first: 5, count: 3}\n",
         "seeds: first must be at least 2,000,000 .* got 5"),
        ("name: t\nlevel: low\ndescription: d\nseeds: {first: 2000000, count: 0}\n", "count must be an integer >= 1"),
        ("name: t\nlevel: mid\ndescription: d\n", "key 'level': expected 'task' or 'low'"),
        ("name: t\nlevel: task\ndescription: d\ntargets: [boss-8]\nsize: 3\n", "unknown key"),
    ]  # fmt: skip
    for i, (text, message) in enumerate(cases):
        folder = tmp_path / str(i)
        folder.mkdir()
        with pytest.raises(ConfigError, match=message):
            load_split(_write(folder, text))
    with pytest.raises(ConfigError, match="no splits configuration 'rooms-99'"):
        load_split("rooms-99")
