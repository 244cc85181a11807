import pytest
from helpers import LEGACY_LINE

from relopush_env.errors import ScenarioError
from relopush_env.scenario import load_scenario, load_scenarios


def test_selectors(tmp_path):
    assert [s.name for s in load_scenarios("boss-8#3:6")] == ["boss-8#3", "boss-8#4", "boss-8#5"]
    assert load_scenario("boss-13#7").name == "boss-13#7"
    with pytest.raises(ScenarioError, match="no instance #100"):
        load_scenario("boss-8#100")
    with pytest.raises(ScenarioError, match="bad instance selector"):
        load_scenario("boss-8#x")
    with pytest.raises(ScenarioError, match="select one with #i"):
        load_scenario("boss-8")
    with pytest.raises(ScenarioError, match="unknown scenario target 'boss-9'"):
        load_scenarios("boss-9")
    f = tmp_path / "mine.txt"
    f.write_text(LEGACY_LINE + "\n" + LEGACY_LINE + "\n\n")
    got = load_scenarios(f"{f}")
    assert [s.name for s in got] == ["mine#0", "mine#1"]
    assert load_scenario(f"{f}#1").name == "mine#1"


@pytest.mark.parametrize(
    ("target", "message"),
    [
        # Negative indices never wrap: #-1 is not the last instance.
        ("boss-8#-1", r"^boss-8#-1: no instance #-1 \(there are 100, #0 to #99\)$"),
        ("boss-8#100", r"^boss-8#100: no instance #100 \(there are 100, #0 to #99\)$"),
        ("boss-8#-3:", r"^boss-8#-3:: instance numbers count from 0 and never from the end, got -3"),
        ("boss-8#0:-1", "count from 0 and never from the end, got -1"),
        # An empty slice names nothing: an error, not an empty list (the environment would draw random instances).
        ("boss-8#5:2", r"^boss-8#5:2: the selection would name no instance \(there are 100, #0 to #99\)$"),
        ("boss-8#100:", "would name no instance"),
        ("boss-8#3:3", "would name no instance"),
        ("gen-eval-8#0:0", r"^gen-eval-8#0:0: the selection would name no instance \(there are 1000, #0 to #999\)$"),
        ("gen-eval-8#-1", r"^gen-eval-8#-1: no instance #-1 \(there are 1000, #0 to #999\)$"),
        ("gen-eval-8#1000", "no instance #1000"),
    ],
)
def test_selections_that_name_nothing_or_count_from_the_end_are_errors(target, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenarios(target)


def test_a_slice_may_end_beyond_the_family():
    assert [s.name for s in load_scenarios("boss-8#98:500")] == ["boss-8#98", "boss-8#99"]
    assert [s.name for s in load_scenarios("gen-eval-8#998:")] == ["gen-eval-8#998", "gen-eval-8#999"]


def test_empty_selections_make_the_environment_fail_clearly(tmp_path):
    import gymnasium as gym

    import relopush_env  # noqa: F401 -- registers the environments

    empty = tmp_path / "none.txt"
    empty.write_text("")
    for target in ("boss-8#5:2", str(empty), "boss-8#-1"):
        with pytest.raises(ScenarioError, match=r"no instance"):
            gym.make("relopush/Push-v0", scenario=target)
    env = gym.make("relopush/Push-v0", scenario="boss-8#3")
    with pytest.raises(ScenarioError, match="would name no instance"):
        env.reset(options={"scenario": "boss-8#5:2"})
    env.close()
