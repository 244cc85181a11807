import json
import math
import os

import numpy as np
import pytest

from planner.plans import (
    Plan,
    PlanError,
    PlanMetrics,
    PushStep,
    TransitStep,
    failed_plan,
    load_plan,
    path_length,
    path_metrics,
    save_plan,
)
from relopush_env.errors import RelopushError
from relopush_env.geometry import Pose, arc_length
from relopush_env.robot import simple_car_step
from relopush_env.scenario import load_scenario

# Floats whose shortest repr is long or special: the JSON round trip must keep every bit (the last is the largest
# magnitude a plan may hold, MAX_MAGNITUDE, less an ulp).
AWKWARD = [0.1 + 0.2, 1.0 / 3.0, math.pi, -0.0, 5e-324, 1e-300, 123456.789e-7, 2.0**-40, -999999.9999999999]


def arc_poses(radius, angle, n, start=(0.0, 0.0, 0.0)):
    steer = math.copysign(math.atan(0.29 / radius), angle)
    return simple_car_step(np.asarray(start), np.linspace(0.0, radius * abs(angle), n + 1), steer, 0.29, 1.0)


def sample_plan():
    t_rows = np.column_stack([np.linspace(0.0, 0.5, 11), np.full(11, 1.0), np.zeros(11), np.ones(11)])
    t_rows[-3:, 3] = -1.0
    t_rows[:8, 0] = AWKWARD[:8]
    push_rows = arc_poses(1.5, 0.3, 9, start=(0.5, 1.0, 0.0))
    steps = (
        TransitStep(t_rows),
        PushStep("b1", "prerelocation", push_rows, Pose(0.95, 1.0, 0.0), Pose(AWKWARD[8], *AWKWARD[:2])),
        PushStep("b2", "relocation", push_rows[:1], (1.0, 2.0, AWKWARD[4]), (1.0, 2.0, 0.25)),
    )
    metrics = PlanMetrics(1.25, AWKWARD[0], 1.25 + AWKWARD[0], 1, 1, 2, 30)
    return Plan("boss-8#0", "boss", True, None, AWKWARD[1], metrics, steps)


def assert_same_plan(a, b):
    for key in ("scenario", "planner", "success", "reason", "failure", "planning_time_s", "metrics"):
        assert getattr(a, key) == getattr(b, key), key
    assert len(a.steps) == len(b.steps)
    for sa, sb in zip(a.steps, b.steps, strict=True):
        assert type(sa) is type(sb)
        assert sa.path.dtype == sb.path.dtype == np.float64
        assert sa.path.tobytes() == sb.path.tobytes()  # bit for bit, -0.0 included
        if isinstance(sa, PushStep):
            assert (sa.object, sa.role) == (sb.object, sb.role)
            assert np.asarray(sa.object_start).tobytes() == np.asarray(sb.object_start).tobytes()
            assert np.asarray(sa.object_end).tobytes() == np.asarray(sb.object_end).tobytes()


# --------------------------------------------------------------------------------------------------- steps


def test_steps_hold_read_only_float64_copies():
    rows = [[0, 0, 0, 1], [0.05, 0, 0, 1]]
    step = TransitStep(rows)
    assert step.path.dtype == np.float64
    assert step.path.shape == (2, 4)
    with pytest.raises(ValueError, match="read-only"):
        step.path[0, 0] = 1.0
    src = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])
    push = PushStep("b1", "delivery", src, [1, 2, 3], np.array([4.0, 5.0, 6.0]))
    src[0, 0] = 9.0
    assert push.path[0, 0] == 0.0
    assert push.object_start == Pose(1.0, 2.0, 3.0)
    assert type(push.object_start[0]) is float
    assert isinstance(push.object_end, Pose)
    assert step.kind == "transit"
    assert push.kind == "push"
    np.testing.assert_array_equal(step.poses, [[0, 0, 0], [0.05, 0, 0]])
    np.testing.assert_array_equal(step.directions, [1, 1])


@pytest.mark.parametrize(
    ("make", "text"),
    [
        (lambda: TransitStep(np.zeros((3, 3))), r"transit path: expected shape \(M, 4\)"),
        (lambda: TransitStep(np.zeros((0, 4))), r"M >= 1"),
        (lambda: TransitStep([[0, 0, 0, 0.5]]), r"transit path\[0\]\[3\]: dir must be \+1 or -1"),
        (lambda: TransitStep([[0, 0, 0, 1], [0, math.nan, 0, 1]]), r"transit path\[1\]\[1\]: expected a finite"),
        (lambda: PushStep("b1", "deliver", np.zeros((1, 3)), (0, 0, 0), (0, 0, 0)), r"push role: expected one of"),
        (lambda: PushStep("", "delivery", np.zeros((1, 3)), (0, 0, 0), (0, 0, 0)), r"push object"),
        (lambda: PushStep("b1", "delivery", np.zeros((1, 4)), (0, 0, 0), (0, 0, 0)), r"push path: expected shape"),
        (lambda: PushStep("b1", "delivery", np.zeros((1, 3)), (0, 0), (0, 0, 0)), r"push object_start"),
        (lambda: PushStep("b1", "delivery", np.zeros((1, 3)), (0, 0, 0), (0, 0, math.inf)), r"push object_end"),
    ],
)
def test_step_construction_errors(make, text):
    with pytest.raises(PlanError, match=text):
        make()


def test_plan_construction_checks_types():
    m = PlanMetrics(0.0, 0.0, 0.0, 0, 0, 0, 0)
    plan = Plan("s", "p", True, None, 1, m, [TransitStep([[0, 0, 0, 1]])])
    assert isinstance(plan.steps, tuple)
    assert plan.planning_time_s == 1.0
    assert plan.n_samples == 1
    with pytest.raises(PlanError, match=r"steps\[0\]: expected a TransitStep or PushStep"):
        Plan("s", "p", True, None, 1.0, m, ([[0, 0, 0, 1]],))
    with pytest.raises(PlanError, match="planning_time_s"):
        Plan("s", "p", True, None, -1.0, m, ())
    with pytest.raises(PlanError, match=r"metrics\.n_expanded"):
        PlanMetrics(0.0, 0.0, 0.0, 0, 0, 0, -1)
    with pytest.raises(PlanError, match=r"metrics\.push_length_m"):
        PlanMetrics(math.nan, 0.0, 0.0, 0, 0, 0, 0)
    assert issubclass(PlanError, RelopushError)
    assert issubclass(PlanError, ValueError)


# --------------------------------------------------------------------------------------------------- metrics


def test_path_length_is_exact_on_arcs_whatever_the_sampling():
    for n in (2, 12, 100):
        poses = arc_poses(1.5, 0.4, n)
        assert path_length(poses) == pytest.approx(0.6, abs=1e-13)
        assert path_length(poses) > arc_length(poses)  # the polyline cuts the corners
    right_reverse = simple_car_step(np.zeros(3), np.linspace(0.0, -0.9, 31), -0.2, 0.29, 1.0)
    assert path_length(right_reverse) == pytest.approx(0.9, abs=1e-13)
    straight = np.column_stack([np.linspace(0, 1, 7), np.linspace(0, 1, 7), np.full(7, math.pi / 4)])
    assert path_length(straight) == pytest.approx(math.sqrt(2), abs=1e-15)
    assert path_length(straight[:1]) == 0.0


def test_path_metrics_counts_roles_and_sums_lengths():
    plan = sample_plan()
    m = path_metrics(plan.steps, n_backtracks=4, n_expanded=12)
    assert m.transit_length_m == pytest.approx(path_length(plan.steps[0].path[:, :3]))
    assert m.push_length_m == pytest.approx(1.5 * 0.3, abs=1e-13)
    assert m.total_length_m == m.push_length_m + m.transit_length_m
    assert (m.n_prerelocations, m.n_relocations, m.n_backtracks, m.n_expanded) == (1, 1, 4, 12)
    assert path_metrics(()) == PlanMetrics(0.0, 0.0, 0.0, 0, 0, 0, 0)


def test_failed_plan():
    sc = load_scenario("boss-8#0")
    plan = failed_plan(
        sc, "boss", "time budget of 120 s exhausted", 120.5, n_backtracks=7, n_expanded=99, failure="time_limit"
    )
    assert (plan.scenario, plan.planner, plan.success, plan.reason) == ("boss-8#0", "boss", False, plan.reason)
    assert plan.steps == ()
    assert plan.metrics == PlanMetrics(0.0, 0.0, 0.0, 0, 0, 7, 99)
    assert failed_plan("x", "relopush", "no candidate", 0.0, failure="dead_end").scenario == "x"
    with pytest.raises(PlanError, match="reason"):
        failed_plan("x", "boss", "", 1.0, failure="dead_end")


# --------------------------------------------------------------------------------------------------- json


def test_json_round_trip_is_exact():
    plan = sample_plan()
    text = plan.to_json()
    back = Plan.from_dict(json.loads(text))
    assert_same_plan(plan, back)
    assert back.to_json() == text
    assert_same_plan(
        failed_plan("s", "p", "why", 0.5, failure="unsolvable"),
        Plan.from_dict(json.loads(failed_plan("s", "p", "why", 0.5, failure="unsolvable").to_json())),
    )


def test_json_layout_follows_the_contract():
    data = json.loads(sample_plan().to_json())
    assert list(data) == ["scenario", "planner", "success", "reason", "failure", "planning_time_s", "metrics", "steps"]
    assert list(data["metrics"]) == ["push_length_m", "transit_length_m", "total_length_m", "n_prerelocations",
                                     "n_relocations", "n_backtracks", "n_expanded"]  # fmt: skip
    transit, push, _ = data["steps"]
    assert set(transit) == {"kind", "path"}
    assert transit["kind"] == "transit"
    assert transit["path"][0][3] == 1
    assert type(transit["path"][0][3]) is int
    assert transit["path"][-1][3] == -1
    assert set(push) == {"kind", "object", "role", "path", "object_start", "object_end"}
    assert len(push["path"][0]) == 3
    assert len(push["object_end"]) == 3
    assert data["reason"] is None
    assert data["failure"] is None
    assert data["success"] is True


@pytest.mark.parametrize(
    ("reason", "kind"),
    [
        ("invalid scenario: b1 overlaps b2", "invalid"),
        ("time limit of 120 s reached", "time_limit"),
        ("no way", "dead_end"),
    ],
)
def test_a_failed_plan_of_an_earlier_version_gets_the_class_its_reason_names(reason, kind):
    data = json.loads(failed_plan("s", "p", reason, 0.5, failure="unsolvable").to_json())
    del data["failure"]
    assert Plan.from_dict(data).failure == kind
    data["success"], data["reason"] = True, None
    assert Plan.from_dict(data).failure is None


def test_failure_classes_are_checked():
    with pytest.raises(PlanError, match="failure: expected one of invalid, time_limit, dead_end, unsolvable or null"):
        failed_plan("s", "p", "why", 0.5, failure="bored")  # type: ignore[arg-type]
    data = json.loads(failed_plan("s", "p", "why", 0.5, failure="dead_end").to_json())
    data["failure"] = "bored"
    with pytest.raises(PlanError, match="plan: failure: expected one of"):
        Plan.from_dict(data)


def test_save_and_load(tmp_path):
    plan = sample_plan()
    path = save_plan(plan, tmp_path / "out" / "plan.json")
    assert path == tmp_path / "out" / "plan.json"
    assert_same_plan(plan, load_plan(path))
    assert [p.name for p in path.parent.iterdir()] == ["plan.json"]  # no temporary left behind


def _mutated(change):
    data = json.loads(sample_plan().to_json())
    change(data)
    return data


def _set(path, value):
    def change(data):
        target = data
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value

    return change


@pytest.mark.parametrize(
    ("change", "text"),
    [
        (_set(["colour"], "red"), "plan.json: unknown key 'colour'"),
        (lambda d: d.pop("metrics"), "plan.json: missing key 'metrics'"),
        (_set(["success"], "yes"), "plan.json: success: expected true or false, got str 'yes'"),
        (_set(["reason"], 3), "plan.json: reason: expected a string or null"),
        (_set(["scenario"], ""), "plan.json: scenario: expected a non-blank name of printable characters"),
        (_set(["scenario"], "boss-8#0\x1b[2J"), "plan.json: scenario: expected a non-blank name"),
        (_set(["planner"], " "), "plan.json: planner: expected a non-blank name"),
        (_set(["steps", 1, "object"], "b1\n"), "plan.json: steps[1].object: expected a non-blank name"),
        (_set(["planning_time_s"], 10**400), "plan.json: planning_time_s: expected a finite number, got int 1000"),
        (
            _set(["steps", 0, "path", 2, 1], 10**400),
            "plan.json: steps[0].path[2][1]: expected a finite number, got int",
        ),
        (_set(["steps", 0, "path", 2, 1], 1e308), "steps[0].path[2][1]: expected a number of magnitude at most 1e+06"),
        (_set(["steps", 1, "object_end", 0], -1e7), "steps[1].object_end[0]: expected a number of magnitude at most"),
        (_set(["planning_time_s"], -1), "plan.json: planning_time_s: expected a number >= 0"),
        (lambda d: d["metrics"].pop("n_expanded"), "plan.json: metrics: missing key 'n_expanded'"),
        (_set(["metrics", "n_relocations"], 2.0), "plan.json: metrics.n_relocations: expected an integer >= 0"),
        (_set(["metrics", "push_length_m"], "1"), "plan.json: metrics.push_length_m: expected a number"),
        (_set(["steps"], {}), "plan.json: steps: expected a list"),
        (_set(["steps", 0, "kind"], "fly"), "plan.json: steps[0].kind: expected 'transit' or 'push'"),
        (_set(["steps", 0, "object"], "b1"), "plan.json: steps[0]: unknown key 'object'"),
        (_set(["steps", 0, "path"], []), "plan.json: steps[0].path: expected at least one row"),
        (_set(["steps", 0, "path", 2, 1], "x"), "plan.json: steps[0].path[2][1]: expected a finite number"),
        (_set(["steps", 0, "path", 2, 1], True), "plan.json: steps[0].path[2][1]: expected a finite number"),
        (_set(["steps", 0, "path", 3, 3], 0.5), "plan.json: steps[0].path[3][3]: dir must be +1 or -1, got 0.5"),
        (_set(["steps", 0, "path", 4], [1, 2, 3]), "plan.json: steps[0].path[4]: expected a list of 4 numbers"),
        (_set(["steps", 1, "path", 7], [1, 2, 3, 4]), "plan.json: steps[1].path[7]: expected a list of 3 numbers"),
        (_set(["steps", 1, "role"], "deliver"), "plan.json: steps[1].role: expected one of delivery, prerelocation"),
        (lambda d: d["steps"][1].pop("object_end"), "plan.json: steps[1]: missing key 'object_end'"),
        (_set(["steps", 1, "object_start"], [1, 2]), "plan.json: steps[1].object_start: expected a pose"),
        (
            _set(["steps", 2, "object_end", 2], None),
            "plan.json: steps[2].object_end[2]: expected a finite number, got NoneType None",
        ),
    ],
)
def test_load_errors_name_the_field_in_one_line(tmp_path, change, text):
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(_mutated(change)))
    with pytest.raises(PlanError) as info:
        load_plan(f)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(str(tmp_path))
    assert text in msg, msg


def test_load_errors_for_files(tmp_path):
    with pytest.raises(PlanError, match=r"missing\.json: no such file$"):
        load_plan(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{\n  "scenario": "x",\n  "steps": [,]\n}\n')
    with pytest.raises(PlanError, match=r"bad\.json: invalid JSON at line 3, column 13: "):
        load_plan(bad)
    nan = tmp_path / "nan.json"
    nan.write_text(sample_plan().to_json().replace('"planning_time_s": 0.3333333333333333', '"planning_time_s": NaN'))
    with pytest.raises(PlanError, match=r"planning_time_s: expected a finite number"):
        load_plan(nan)
    with pytest.raises(PlanError, match="is a folder, not a file"):
        load_plan(tmp_path)
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(PlanError, match=r"deep\.json: invalid JSON: lists or mappings nested too deeply$"):
        load_plan(deep)
    digits = tmp_path / "digits.json"
    digits.write_text(sample_plan().to_json().replace("0.3333333333333333", "1" * 5000))
    with pytest.raises(PlanError, match=r"digits\.json: invalid JSON: a number has too many digits$"):
        load_plan(digits)
    latin = tmp_path / "latin.json"
    latin.write_bytes(sample_plan().to_json().replace('"boss-8#0"', '"caf\xe9"').encode("latin-1"))
    with pytest.raises(PlanError, match=r"latin\.json: not UTF-8 text: byte 0xe9 at position \d+$"):
        load_plan(latin)
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    with pytest.raises(PlanError, match=r"pipe\.json: is not a regular file"):
        load_plan(fifo)


def test_steps_built_in_code_refuse_huge_numbers():
    with pytest.raises(PlanError, match=r"push path\[1\]\[0\]: expected a finite number of magnitude at most 1e\+06"):
        PushStep("b1", "delivery", [[0.0, 0.0, 0.0], [1e308, 0.0, 0.0]], (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(PlanError, match="push object_end: expected a finite pose"):
        PushStep("b1", "delivery", [[0.0, 0.0, 0.0]], (0.0, 0.0, 0.0), (10**400, 0.0, 0.0))
