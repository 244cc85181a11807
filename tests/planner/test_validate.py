"""The plan validator against hand-built plans (constructed from the contract, no planner involved).

Every valid plan here is built from DESIGN sections 2-3 directly: contact poses from ``spec.contact_offset``,
arcs from ``simple_car_step``, box poses by composing the robot pose with the contact offset. Each rule is then
shown to fire on a mutated copy, and only that rule.
"""

import ast
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from planner.plans import Plan, PushStep, TransitStep, failed_plan, load_plan, path_metrics, save_plan
from planner.validate import RULES, ValidationTolerances, Violation, load_tolerances, validate_plan
from relopush_env.errors import ConfigError
from relopush_env.geometry import compose
from relopush_env.robot import load_robot_spec, simple_car_step
from relopush_env.scenario import Scenario, save_scenario
from scripts.cli import main

SPEC = load_robot_spec("mushr")
CONTACT = SPEC.contact_offset(0.075)  # 0.45 m: box centre to rear axle at contact, 0.15 m box


# --------------------------------------------------------------------------------------------------- builders


def straight(start, length, n):
    """n + 1 poses on a straight line from ``start`` (negative length: backwards, heading kept)."""
    s = np.linspace(0.0, length, n + 1)
    x, y, yaw = start
    return np.column_stack([x + s * math.cos(yaw), y + s * math.sin(yaw), np.full(n + 1, yaw)])


def arc(start, radius, angle, n, reverse=False):
    """n + 1 poses on an exact simple-car arc of ``radius`` turning by ``angle`` (sign: left > 0)."""
    length = radius * abs(angle)
    steer = math.copysign(math.atan(SPEC.wheelbase / radius), angle) * (-1 if reverse else 1)
    ds = np.linspace(0.0, length, n + 1) * (-1 if reverse else 1)
    return simple_car_step(np.asarray(start, dtype=float), ds, steer, SPEC.wheelbase, 1.0)


def transit(poses, gear=1.0):
    gears = np.broadcast_to(np.asarray(gear, dtype=float), (len(poses),))
    return TransitStep(np.column_stack([poses, gears]))


def contact_pose(box_pose, side, half=0.075):
    psi = box_pose[2] + side * math.pi / 2
    off = SPEC.contact_offset(half)
    return np.array([box_pose[0] - off * math.cos(psi), box_pose[1] - off * math.sin(psi), psi])


def push(obj, role, poses, box_start):
    """A push whose box end is the contract's rigid end pose: robot end composed with the contact offset."""
    p0, b0 = poses[0], np.asarray(box_start, dtype=float)
    c, s = math.cos(p0[2]), math.sin(p0[2])
    d = b0[:2] - p0[:2]
    offset = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], b0[2] - p0[2]])
    end = compose(poses[-1], offset)
    return PushStep(obj, role, poses, tuple(b0), tuple(end))


def plan_of(name, steps, **overrides):
    metrics = dataclasses.replace(path_metrics(steps), **overrides)
    return Plan(name, "hand", True, None, 0.01, metrics, tuple(steps))


def with_step(plan, i, step):
    steps = list(plan.steps)
    steps[i] = step
    return plan_of(plan.scenario, steps)


def scenario(name, boxes, goals, robot=(0.5, 1.0, 0.0), workspace=(0.3, 0.0, 4.0, 2.0), size=(0.15, 0.15)):
    return Scenario.from_dict(
        {
            "name": name,
            "workspace": dict(zip(("x_min", "y_min", "x_max", "y_max"), workspace, strict=True)),
            "robot": {"pose": list(robot), "spec": "mushr"},
            "objects": [{"id": k, "pose": list(v), "size": list(size)} for k, v in boxes.items()],
            "goals": [{"object": k, "pose": list(v)} for k, v in goals.items()],
        }
    )


def one_box(**kw):
    """Robot at x 0.5 facing a box at x 1.6; its goal 1 m straight ahead."""
    boxes = kw.pop("boxes", {"b1": (1.6, 1.0, 0.0)})
    goals = kw.pop("goals", {"b1": (2.6, 1.0, 0.0)})
    return scenario("one", boxes, goals, **kw)


def one_box_plan():
    """Forward 0.65 m to the contact pose (13 samples of 0.05 m), push 1 m straight (20 x 0.05 m) to the goal."""
    approach = straight((0.5, 1.0, 0.0), 0.65, 13)
    pushing = straight(tuple(approach[-1]), 1.0, 20)
    return plan_of("one", [transit(approach), push("b1", "delivery", pushing, (1.6, 1.0, 0.0))])


def two_box():
    """Plan: deliver b1 straight, back off, arc (r 1.2) to the contact pose of b2 (side 1), arc push (r 1.5)."""
    approach = straight((0.5, 1.0, 0.0), 0.65, 13)
    push1 = straight(approach[-1], 1.0, 20)
    back = straight(push1[-1], -0.6, 12)
    turn = arc(back[-1], 1.2, math.pi / 2, 40)
    b2 = (turn[-1, 0], turn[-1, 1] + CONTACT, 0.0)  # box heading 0, pushed on side 1 (heading pi/2)
    push2 = arc(turn[-1], 1.5, 0.4, 12)
    steps = [
        transit(approach),
        push("b1", "delivery", push1, (1.6, 1.0, 0.0)),
        transit(back, -1.0),
        transit(turn),
        push("b2", "delivery", push2, b2),
    ]
    goal2 = steps[-1].object_end
    sc = scenario(
        "two",
        {"b1": (1.6, 1.0, 0.0), "b2": b2},
        {"b1": (2.6, 1.0, 0.0), "b2": goal2},
        workspace=(0.0, 0.0, 4.0, 4.0),
    )
    return sc, plan_of("two", steps)


def prerelocation_plan():
    """Push b1 halfway (prerelocation), then on from the same contact to the goal (delivery)."""
    approach = straight((0.5, 1.0, 0.0), 0.65, 13)
    first = straight(approach[-1], 0.5, 10)
    second = straight(first[-1], 0.5, 10)
    mid = (2.1, 1.0, 0.0)
    return plan_of(
        "one",
        [transit(approach), push("b1", "prerelocation", first, (1.6, 1.0, 0.0)), push("b1", "delivery", second, mid)],
    )


def fired(sc, plan, tol=None):
    report = validate_plan(sc, plan, tol)
    assert report.rules <= RULES.keys()
    return report.rules, report


# --------------------------------------------------------------------------------------------------- valid plans


def test_one_box_plan_is_valid():
    assert one_box().problems() == ()
    report = validate_plan(one_box(), one_box_plan())
    assert report.ok, report.violations
    assert report.violations == ()
    assert (report.n_steps, report.n_samples) == (2, 14 + 21)
    assert report.summary() == "valid: 2 steps, 35 samples"


def test_two_box_plan_with_arcs_reverse_and_side_one_is_valid():
    sc, plan = two_box()
    assert sc.problems() == ()
    report = validate_plan(sc, plan)
    assert report.ok, report.violations


def test_prerelocation_plan_is_valid():
    report = validate_plan(one_box(), prerelocation_plan())
    assert report.ok, report.violations
    assert report.recomputed.n_prerelocations == 1


def test_recomputed_lengths_are_the_arc_lengths():
    sc, plan = two_box()
    m = validate_plan(sc, plan).recomputed
    # Closed forms: pushes 1 m straight + 1.5 m x 0.4 rad; transits 0.65 + 0.6 straight + 1.2 m x pi/2.
    assert m.push_length_m == pytest.approx(1.0 + 0.6, abs=1e-12)
    assert m.transit_length_m == pytest.approx(0.65 + 0.6 + 1.2 * math.pi / 2, abs=1e-12)
    assert m.total_length_m == pytest.approx(m.push_length_m + m.transit_length_m, abs=1e-12)


def test_recomputed_metrics_agree_with_path_metrics():
    # Two independent implementations of the contract's lengths (validator and planner.plans).
    for sc, plan in (two_box(), (one_box(), prerelocation_plan())):
        rec = validate_plan(sc, plan).recomputed
        ref = path_metrics(plan.steps)
        for key in ("push_length_m", "transit_length_m", "total_length_m"):
            assert getattr(rec, key) == pytest.approx(getattr(ref, key), rel=1e-12)
        assert (rec.n_prerelocations, rec.n_relocations) == (ref.n_prerelocations, ref.n_relocations)


def test_search_counts_are_passed_through():
    plan = plan_of("one", list(one_box_plan().steps), n_backtracks=3, n_expanded=17)
    report = validate_plan(one_box(), plan)
    assert report.ok
    assert (report.recomputed.n_backtracks, report.recomputed.n_expanded) == (3, 17)


def test_cusp_with_repeated_sample_and_zero_length_transit_are_valid():
    # Back up 0.04 m first (the cusp sample repeated), then forward to the contact pose; a one-sample transit
    # between approach and push is a legal no-op.
    back = straight((0.5, 1.0, 0.0), -0.04, 1)
    fwd = straight(back[-1], 0.69, 14)
    rows = np.vstack([np.column_stack([back, -np.ones(2)]), np.column_stack([fwd, np.ones(15)])])
    plan = one_box_plan()
    steps = [TransitStep(rows), transit(fwd[-1:]), plan.steps[1]]
    report = validate_plan(one_box(), plan_of("one", steps))
    assert report.ok, report.violations


# --------------------------------------------------------------------------------------------------- form


def test_wrong_scenario_name():
    plan = dataclasses.replace(one_box_plan(), scenario="other")
    rules, report = fired(one_box(), plan)
    assert rules == {"scenario-name"}
    assert report.violations[0].step is None
    assert "'other'" in report.violations[0].message


def test_failed_plan_is_checked_for_form_only():
    plan = Plan("one", "hand", False, "time budget exhausted", 120.0, path_metrics(()), (), "time_limit")
    report = validate_plan(one_box(), plan)
    assert report.ok
    assert not report.plan_success
    assert report.summary() == "valid (failed plan: form only): 0 steps, 0 samples"
    # A failed plan carries no steps: steps under a failure are refused, and not replayed (this one is
    # discontinuous, yet only failed-steps fires) ...
    junk = (transit(straight((3.0, 1.5, 1.0), 0.2, 4)),)
    rules, report = fired(one_box(), dataclasses.replace(plan, steps=junk))
    assert rules == {"failed-steps"}
    assert report.violations[0].message == "a failed plan carries no steps, got 1"
    assert report.summary() == "INVALID (failed plan: form only): 1 violation(s) in 1 steps, 5 samples: failed-steps x1"
    # ... but it needs a reason, and a successful plan needs none.
    rules, _ = fired(one_box(), dataclasses.replace(plan, reason=None))
    assert rules == {"reason"}
    rules, _ = fired(one_box(), dataclasses.replace(one_box_plan(), reason="because"))
    assert rules == {"reason"}
    # ... and the class of its failure, and a successful plan names none.
    rules, _ = fired(one_box(), dataclasses.replace(plan, failure=None))
    assert rules == {"failure"}
    rules, _ = fired(one_box(), dataclasses.replace(one_box_plan(), failure="dead_end"))
    assert rules == {"failure"}


def test_metrics_mismatch():
    plan = one_box_plan()
    m = plan.metrics
    bad = dataclasses.replace(plan, metrics=dataclasses.replace(m, push_length_m=m.push_length_m + 0.01))
    rules, report = fired(one_box(), bad)
    assert rules == {"metrics"}
    assert "push_length_m" in report.violations[0].message
    # Within 1e-6 relative is fine; role counts must be exact.
    near = dataclasses.replace(m, push_length_m=m.push_length_m * (1 + 1e-7), total_length_m=m.total_length_m)
    assert validate_plan(one_box(), dataclasses.replace(plan, metrics=near)).ok
    counts = dataclasses.replace(m, n_relocations=1)
    rules, report = fired(one_box(), dataclasses.replace(plan, metrics=counts))
    assert rules == {"metrics"}
    assert "n_relocations" in report.violations[0].message


# --------------------------------------------------------------------------------------------------- motion


def test_gap_in_continuity():
    plan = one_box_plan()
    approach = plan.steps[0].path[:-1]  # stop one sample (0.05 m) short of the contact pose
    rules, report = fired(one_box(), with_step(plan, 0, TransitStep(approach)))
    assert rules == {"continuity"}
    (v,) = report.violations
    assert (v.step, v.sample) == (1, 0)
    assert "gap 0.05 m" in v.message


def test_first_step_must_start_at_the_robot_pose():
    plan = one_box_plan()
    shifted = plan.steps[0].path.copy()
    shifted[0, 2] = 0.01  # heading off by 0.01 rad at the start only
    rules, report = fired(one_box(), with_step(plan, 0, TransitStep(shifted)))
    assert "continuity" in rules
    v = next(v for v in report.violations if v.rule == "continuity")
    assert (v.step, v.sample) == (0, 0)
    assert "robot pose" in v.message


def test_spacing_above_five_centimetres():
    plan = one_box_plan()
    path = plan.steps[0].path.copy()
    path[5, 0] += 0.01  # pair 4->5 becomes 0.06 m, 5->6 0.04 m: still straight and forward
    rules, report = fired(one_box(), with_step(plan, 0, TransitStep(path)))
    assert rules == {"spacing"}
    (v,) = report.violations
    assert (v.step, v.sample) == (0, 5)
    assert "0.06 m apart" in v.message


def test_spacing_tolerance_is_configurable():
    plan = one_box_plan()
    path = plan.steps[0].path.copy()
    path[5, 0] += 0.01
    loose = ValidationTolerances(max_spacing_m=0.07)
    assert validate_plan(one_box(), with_step(plan, 0, TransitStep(path)), loose).ok


def test_sideways_step():
    # On the r 1.2 m arc transit (samples 0.047 m apart) shift sample 20 by 3 mm across its heading.
    sc, plan = two_box()
    path = plan.steps[3].path.copy()
    yaw = path[20, 2]
    path[20, :2] += 0.003 * np.array([-math.sin(yaw), math.cos(yaw)])
    rules, report = fired(sc, with_step(plan, 3, TransitStep(path)))
    assert rules == {"sideways"}
    (v,) = report.violations  # pairs 19->20 and 20->21 form one run
    assert (v.step, v.sample) == (3, 20)
    assert v.message.startswith("pairs 19->20 to 20->21 (2), worst: samples ")


def test_sideways_allows_the_chord_of_an_arc_but_not_more():
    # A pose on an arc, with its heading turned back to the chord's start heading, is sideways motion.
    sc, plan = two_box()
    path = plan.steps[3].path.copy()
    path[20, 2] = path[19, 2]
    rules, _ = fired(sc, with_step(plan, 3, TransitStep(path)))
    assert "sideways" in rules


def test_sideways_bound_is_the_s_bend_at_full_steering():
    # An S-bend at r_free (0.024 m left, 0.024 m right) sampled only at its ends: the heading comes back to 0
    # and the robot is c^2 / (4 r_free) to the side; that is feasible, 1.5 times as much is not.
    sc = one_box(goals={"b1": (1.6, 1.0, 0.0)})  # the box is at its goal already
    steer = math.atan(SPEC.wheelbase / SPEC.r_free)
    start = np.array([0.5, 1.0, 0.0])
    mid = simple_car_step(start, 0.024, steer, SPEC.wheelbase, 1.0)
    end = simple_car_step(mid, 0.024, -steer, SPEC.wheelbase, 1.0)
    c = float(np.hypot(*(end[:2] - start[:2])))
    assert end[2] == pytest.approx(0.0, abs=1e-15)
    assert end[1] - 1.0 == pytest.approx(c**2 / (4 * SPEC.r_free), rel=1e-3)
    assert validate_plan(sc, plan_of("one", [transit(np.array([start, end]))])).ok
    wider = end + np.array([0.0, 0.5 * (end[1] - 1.0), 0.0])
    rules, _ = fired(sc, plan_of("one", [transit(np.array([start, wider]))]))
    assert rules == {"sideways"}


def test_heading_one_sample_late_is_sideways():
    sc, plan = two_box()
    path = plan.steps[3].path.copy()
    path[1:, 2] = path[:-1, 2]  # positions on the arc, each heading that of the previous sample
    path = np.vstack([path, plan.steps[3].path[-1]])
    rules, _ = fired(sc, with_step(plan, 3, TransitStep(path)))
    assert "sideways" in rules


def test_radius_below_r_push_while_pushing():
    # The same geometry as two_box, the arc push at 1.30 m (above r_free 1.01 m, below r_push 1.43 m).
    sc, plan = two_box()
    tight = arc(plan.steps[4].path[0], 1.30, 0.4, 12)
    step = push("b2", "delivery", tight, plan.steps[4].object_start)
    sc = scenario(
        "two",
        {"b1": (1.6, 1.0, 0.0), "b2": step.object_start},
        {"b1": (2.6, 1.0, 0.0), "b2": step.object_end},
        workspace=(0.0, 0.0, 4.0, 4.0),
    )
    rules, report = fired(sc, with_step(plan, 4, step))
    assert rules == {"radius"}
    (v,) = report.violations
    assert (v.step, v.sample) == (4, 1)
    assert "radius 1.3 m < r_push 1.4" in v.message


def test_push_at_r_push_exactly_is_valid_and_transit_below_r_free_is_not():
    sc, plan = two_box()
    at_limit = arc(plan.steps[4].path[0], SPEC.r_push, 0.4, 12)
    step = push("b2", "delivery", at_limit, plan.steps[4].object_start)
    sc2 = scenario(
        "two",
        {"b1": (1.6, 1.0, 0.0), "b2": step.object_start},
        {"b1": (2.6, 1.0, 0.0), "b2": step.object_end},
        workspace=(0.0, 0.0, 4.0, 4.0),
    )
    assert validate_plan(sc2, with_step(plan, 4, step)).ok
    # A transit wiggle at radius 0.9 m < r_free: replace the back-off by a reverse arc and back.
    start = plan.steps[2].path[0, :3]
    out_ = arc(start, 0.9, 0.1, 2, reverse=True)
    rows = np.vstack([np.column_stack([out_, -np.ones(3)])])
    rules, report = fired(sc, plan_of("two", [*plan.steps[:2], TransitStep(rows)]))
    assert "radius" in rules
    assert any("radius 0.9 m < r_free 1.0085" in v.message for v in report.violations if v.rule == "radius")


def test_turning_in_place_is_a_radius_violation():
    plan = one_box_plan()
    path = plan.steps[0].path.copy()
    turned = path[3].copy()
    turned[2] = 0.02  # at the position of sample 3: turn by 0.02 rad and back
    path = np.insert(path, 4, [turned, path[3]], axis=0)
    rules, report = fired(one_box(), with_step(plan, 0, TransitStep(path)))
    assert rules == {"radius"}
    (v,) = report.violations
    assert (v.step, v.sample) == (0, 4)
    assert "radius 0 m" in v.message


def test_reverse_while_pushing():
    # Push 0.1 m too far and back again: the box ends at the goal, but the robot reversed with it.
    plan = one_box_plan()
    start = plan.steps[1].path[0]
    poses = np.vstack([straight(start, 1.1, 22), straight(straight(start, 1.1, 22)[-1], -0.1, 2)[1:]])
    step = push("b1", "delivery", poses, (1.6, 1.0, 0.0))
    rules, report = fired(one_box(), with_step(plan, 1, step))
    assert rules == {"push-reverse"}
    (v,) = report.violations
    assert (v.step, v.sample) == (1, 23)


def test_dir_flag_wrong():
    sc, plan = two_box()
    rows = plan.steps[2].path.copy()
    rows[:, 3] = 1.0  # the back-off is driven in reverse but flagged forward
    rules, report = fired(sc, with_step(plan, 2, TransitStep(rows)))
    assert rules == {"direction"}
    (v,) = report.violations
    assert (v.step, v.sample) == (2, 1)
    assert "reverse" in v.message
    # One flipped flag in the middle of a forward run is found at that sample (the gear reaching it).
    rows = plan.steps[0].path.copy()
    rows[7, 3] = -1.0
    rules, report = fired(sc, with_step(plan, 0, TransitStep(rows)))
    assert rules == {"direction"}
    assert [(v.step, v.sample) for v in report.violations] == [(0, 7)]


def test_dir_of_the_first_row_is_the_first_gear():
    sc, plan = two_box()
    rows = plan.steps[2].path.copy()
    rows[0, 3] = 1.0
    rules, report = fired(sc, with_step(plan, 2, TransitStep(rows)))
    assert rules == {"direction"}
    assert [(v.step, v.sample) for v in report.violations] == [(2, 0)]


# --------------------------------------------------------------------------------------------------- pushes


def test_first_push_pose_not_in_contact():
    # Approach and push both stop 1 cm short: continuous, and the box would still end at its goal if the robot
    # were touching it, but the bumper is 1 cm from the face at the first push pose.
    plan = one_box_plan()
    approach = plan.steps[0].path.copy()
    approach[-1, 0] -= 0.01
    poses = plan.steps[1].path - np.array([0.01, 0.0, 0.0])
    step = PushStep("b1", "delivery", poses, (1.6, 1.0, 0.0), (2.6, 1.0, 0.0))
    rules, report = fired(one_box(), plan_of("one", [TransitStep(approach), step]))
    assert rules == {"push-contact"}
    (v,) = report.violations
    assert (v.step, v.sample) == (1, 0)
    assert "off by 0.01 m" in v.message
    assert "side 0" in v.message


def test_object_start_not_the_current_pose():
    plan = one_box_plan()
    s = plan.steps[1]
    step = PushStep("b1", "delivery", s.path, (1.6, 1.0, math.pi / 2), s.object_end)  # a square's symmetry
    rules, report = fired(one_box(), with_step(plan, 1, step))
    assert rules == {"push-start"}
    assert "1.5708 rad" in report.violations[0].message


def test_box_not_rigid():
    # The plan claims the box turned 0.05 rad on the bumper while the robot drove straight.
    plan = one_box_plan()
    s = plan.steps[1]
    step = PushStep("b1", "delivery", s.path, s.object_start, (2.6, 1.0, 0.05))
    rules, report = fired(one_box(), with_step(plan, 1, step))
    assert rules == {"push-rigid"}
    assert "0.05 rad" in report.violations[0].message


def test_object_end_wrong():
    plan = one_box_plan()
    s = plan.steps[1]
    step = PushStep("b1", "delivery", s.path, s.object_start, (2.7, 1.0, 0.0))
    rules, report = fired(one_box(), with_step(plan, 1, step))
    assert rules == {"push-rigid"}
    assert "off by 0.1 m" in report.violations[0].message


def test_rectangular_box_contact_uses_the_half_extent_of_the_pushed_side():
    # A 0.30 x 0.15 box standing at heading pi/2 is 0.15 m deep along +x: pushed on side 3, contact at 0.45 m.
    sc = one_box(boxes={"b1": (1.6, 1.0, math.pi / 2)}, goals={"b1": (2.6, 1.0, -math.pi / 2)}, size=(0.3, 0.15))
    assert sc.problems() == ()
    plan = one_box_plan()
    step = PushStep("b1", "delivery", plan.steps[1].path, (1.6, 1.0, math.pi / 2), (2.6, 1.0, math.pi / 2))
    report = validate_plan(sc, with_step(plan, 1, step))
    assert report.ok, report.details()  # goal heading -pi/2 is the same pose for a rectangle (symmetry pi)
    # Lying at heading 0 it is 0.30 m deep: the contact pose is 0.525 m behind its centre, the robot is in it.
    sc = one_box(boxes={"b1": (1.6, 1.0, 0.0)}, goals={"b1": (2.6, 1.0, 0.0)}, size=(0.3, 0.15))
    rules, report = fired(sc, plan)
    assert {"push-contact", "robot-box"} <= rules
    v = next(v for v in report.violations if v.rule == "push-contact")
    assert "side 0, (1.075, 1, 0), off by 0.075 m" in v.message


def test_unknown_pushed_object():
    plan = one_box_plan()
    s = plan.steps[1]
    step = PushStep("b9", "delivery", s.path, s.object_start, s.object_end)
    rules, _ = fired(one_box(), with_step(plan, 1, step))
    assert "push-object" in rules
    assert "end-goal" in rules


def test_delivery_not_at_goal_and_end_not_at_goal():
    plan = one_box_plan()
    short = straight(plan.steps[1].path[0], 0.9, 18)
    rules, report = fired(one_box(), with_step(plan, 1, push("b1", "delivery", short, (1.6, 1.0, 0.0))))
    assert rules == {"delivery-goal", "end-goal"}
    rules, report = fired(one_box(), with_step(plan, 1, push("b1", "relocation", short, (1.6, 1.0, 0.0))))
    assert rules == {"end-goal"}
    (v,) = report.violations
    assert v.step is None
    assert "'b1'" in v.message
    assert "off by 0.1 m" in v.message


def test_goal_orientation_is_modulo_the_box_symmetry():
    # The box ends at heading 0; a goal heading of pi/2 is the same pose for a square box.
    sc = one_box(goals={"b1": (2.6, 1.0, math.pi / 2)})
    assert validate_plan(sc, one_box_plan()).ok
    sc = one_box(goals={"b1": (2.6, 1.0, 0.01)})
    rules, _ = fired(sc, one_box_plan())
    assert rules == {"delivery-goal", "end-goal"}


def test_prerelocation_must_be_followed_by_a_delivery():
    plan = prerelocation_plan()
    s = plan.steps[2]
    step = PushStep("b1", "relocation", s.path, s.object_start, s.object_end)
    rules, report = fired(one_box(), with_step(plan, 2, step))
    assert rules == {"prerelocation-order"}
    assert report.violations[0].step == 1


def test_a_prerelocation_onto_the_goal_then_an_empty_delivery_is_degenerate():
    # The plan a grid point on the goal used to give: the "prerelocation" already delivers the box, and the
    # "delivery" after it is one sample where the robot stands.
    approach = straight((0.5, 1.0, 0.0), 0.65, 13)
    first = straight(approach[-1], 1.0, 20)
    steps = [transit(approach), push("b1", "prerelocation", first, (1.6, 1.0, 0.0)),
             push("b1", "delivery", first[-1:], (2.6, 1.0, 0.0))]  # fmt: skip
    rules, report = fired(one_box(), plan_of("one", steps))
    assert rules == {"push-degenerate"}
    (v,) = report.violations
    assert v.step == 2
    assert "push of 'b1' (delivery) has 1 sample(s) and length 0 m" in v.message
    # The same delivery as one push is valid.
    one_leg = [transit(approach), push("b1", "delivery", first, (1.6, 1.0, 0.0))]
    assert validate_plan(one_box(), plan_of("one", one_leg)).ok


def test_a_push_of_two_samples_that_does_not_move_is_degenerate():
    plan = one_box_plan()
    still = np.repeat(plan.steps[1].path[-1:], 2, axis=0)
    steps = [*plan.steps, push("b1", "delivery", still, plan.steps[1].object_end)]
    rules, report = fired(one_box(), plan_of("one", steps))
    assert rules == {"push-degenerate"}
    assert report.violations[0].step == 2


def test_the_world_carries_the_pushed_box():
    # After the prerelocation the box is at x 2.1: a delivery claiming it still starts at 1.6 is wrong.
    plan = prerelocation_plan()
    s = plan.steps[2]
    step = PushStep("b1", "delivery", s.path, (1.6, 1.0, 0.0), s.object_end)
    rules, _ = fired(one_box(), with_step(plan, 2, step))
    assert rules == {"push-start"}


# --------------------------------------------------------------------------------------------------- collisions


def test_robot_outside_the_workspace():
    # Reverse 0.15 m first: the robot's back (0.12 m behind the axle) reaches x 0.23 < x_min 0.3.
    back = straight((0.5, 1.0, 0.0), -0.15, 3)
    fwd = straight(back[-1], 0.8, 16)
    rows = np.vstack([np.column_stack([back, -np.ones(4)]), np.column_stack([fwd[1:], np.ones(16)])])
    plan = one_box_plan()
    rules, report = fired(one_box(), with_step(plan, 0, TransitStep(rows)))
    assert rules == {"robot-outside"}
    (v,) = report.violations
    # Outside while the back is beyond 0.3: axle x < 0.42, i.e. samples 2, 3 (back) and 4 (fwd at 0.40).
    assert (v.step, v.sample) == (0, 2)
    assert "samples 2-4 (3)" in v.message
    assert "0.07 m outside" in v.message
    assert validate_plan(one_box(workspace=(0.0, 0.0, 4.0, 2.0)), with_step(plan, 0, TransitStep(rows))).ok


def test_pushed_box_outside_the_workspace():
    # The goal sits 0.025 m beyond x_max 2.65: the box leaves the workspace; the robot does not.
    rules, report = fired(one_box(workspace=(0.3, 0.0, 2.65, 2.0)), one_box_plan())
    assert rules == {"box-outside"}
    (v,) = report.violations
    # Box front face at 1.675 + 0.05 i > 2.65 from i = 20 (2.675): only the last sample.
    assert (v.step, v.sample) == (1, 20)
    assert "0.025 m outside" in v.message


def test_pushed_box_overlaps_another_box():
    # b2 just beyond b1's goal: b1's front face (robot x + 0.525) passes b2's back face 2.585 at samples 19 (by
    # 0.04 m) and 20 (by 0.09 m).
    sc = one_box(
        boxes={"b1": (1.6, 1.0, 0.0), "b2": (2.66, 1.0, 0.0)}, goals={"b1": (2.6, 1.0, 0.0), "b2": (2.66, 1.0, 0.0)}
    )
    rules, report = fired(sc, one_box_plan())
    assert rules == {"box-box"}
    (v,) = report.violations
    assert (v.step, v.sample) == (1, 19)
    assert "samples 19-20 (2)" in v.message
    assert "'b2'" in v.message
    assert "by 0.09 m" in v.message


def test_robot_overlaps_a_box_first_sample_matches_shapely():
    # b2 beside the approach, its lower face 0.0175 m inside the robot's band: the robot grazes it in transit
    # and at the start of the push.
    b2 = (1.0, 1.2, 0.0)
    sc = one_box(boxes={"b1": (1.6, 1.0, 0.0), "b2": b2}, goals={"b1": (2.6, 1.0, 0.0), "b2": b2})
    plan = one_box_plan()
    rules, report = fired(sc, plan)
    assert rules == {"robot-box"}
    box_poly = shapely.Polygon(sc.box("b2").corners())
    for v in report.violations:
        poses = plan.steps[v.step].path[:, :3]
        hits = [
            i
            for i, p in enumerate(poses)
            if shapely.Polygon(SPEC.footprint.corners(p)).intersection(box_poly).area > 1e-9
        ]
        assert v.sample == hits[0]
        assert "'b2'" in v.message
    assert [v.step for v in report.violations] == [0, 1]


def test_touching_is_not_overlapping():
    # At the contact pose the bumper touches the box face exactly; the transit ends there and is valid.
    plan = one_box_plan()
    sc = one_box()
    assert SPEC.footprint.corners(plan.steps[0].path[-1, :3])[:, 0].max() == pytest.approx(
        sc.box("b1").corners()[:, 0].min()
    )
    assert validate_plan(sc, plan).ok


# --------------------------------------------------------------------------------------------------- scale


def long_plan():
    """About 3000 samples, 13 boxes: 12 loops of a 1.2 m circle, a straight run, 50 m of circular pushing."""
    n_loop = 160
    loops = arc((2.0, 0.8, 0.0), 1.2, 2 * math.pi * 12, n_loop * 12)
    run = straight(loops[-1], 2.5, 50)
    box = (run[-1, 0] + CONTACT, 0.8, 0.0)
    pushing = arc(run[-1], 1.5, 50.0 / 1.5, 1000)
    steps = [transit(loops), transit(run), push("b1", "delivery", pushing, box)]
    boxes = {"b1": box} | {f"b{i}": (0.3 + 0.55 * i, 7.5, 0.0) for i in range(2, 14)}
    goals = {"b1": steps[-1].object_end} | {k: v for k, v in boxes.items() if k != "b1"}
    sc = scenario("long", boxes, goals, robot=(2.0, 0.8, 0.0), workspace=(0.0, 0.0, 8.0, 8.0))
    return sc, plan_of("long", steps)


def test_long_plan_with_thirteen_boxes_is_valid():
    sc, plan = long_plan()
    assert plan.n_samples > 2900
    assert len(sc.objects) == 13
    assert sc.problems() == ()
    report = validate_plan(sc, plan)
    assert report.ok, report.violations[:3]
    assert report.recomputed.push_length_m == pytest.approx(50.0, rel=1e-9)


def test_a_path_through_a_box_reports_one_violation_per_run():
    sc, plan = long_plan()
    # Put b2 on the transit circle: every loop passes through it, one run per pass.
    boxes = {b.id: tuple(b.pose) for b in sc.objects} | {"b2": (2.0, 3.2, 0.0)}
    goals = {g.object: tuple(g.pose) for g in sc.goals} | {"b2": (2.0, 3.2, 0.0)}
    sc2 = scenario("long", boxes, goals, robot=(2.0, 0.8, 0.0), workspace=(0.0, 0.0, 8.0, 8.0))
    report = validate_plan(sc2, plan)
    assert report.rules == {"robot-box"}
    assert len(report.violations) == 12
    assert all(v.step == 0 for v in report.violations)


# --------------------------------------------------------------------------------------------------- api


def test_every_rule_is_exercised_by_a_test():
    # Each rule code of the validator is exercised by a mutation test above (fired() checks it is documented).
    codes = {v for v in RULES}
    source = Path(__file__).read_text()
    assert {c for c in codes if f'"{c}"' not in source} == set()


def test_violation_text_and_summary():
    v = Violation(3, 17, "spacing", "samples 16->17 are 0.06 m apart (limit 0.05 m)")
    assert str(v) == "step 3, sample 17: [spacing] samples 16->17 are 0.06 m apart (limit 0.05 m)"
    assert str(Violation(None, None, "end-goal", "x")) == "plan: [end-goal] x"
    plan = one_box_plan()
    path = plan.steps[0].path.copy()
    path[5, 0] += 0.01
    report = validate_plan(one_box(), with_step(plan, 0, TransitStep(path)))
    assert report.summary() == "INVALID: 1 violation(s) in 2 steps, 35 samples: spacing x1"


def test_tolerances_reject_bad_values_and_load_from_yaml(tmp_path):
    with pytest.raises(ConfigError, match="goal_m"):
        ValidationTolerances(goal_m=-1.0)
    with pytest.raises(ConfigError, match="radius_rel"):
        ValidationTolerances(radius_rel=1.0)
    f = tmp_path / "tol.yaml"
    f.write_text("goal_m: 0.03\nmax_spacing_m: 0.1\n")
    tol = load_tolerances(f)
    assert (tol.goal_m, tol.max_spacing_m, tol.pose_m) == (0.03, 0.1, 1e-6)
    f.write_text("goal_xy: 0.03\n")
    with pytest.raises(ConfigError, match="unknown key 'goal_xy'"):
        load_tolerances(f)


def test_validator_imports_no_planner_code():
    # Independence (DESIGN section 3): geometry, scenario and robot of relopush_env, and the Plan data types.
    source = Path(__file__).resolve().parents[2] / "planner" / "validate.py"
    imported = set()
    for node in ast.walk(ast.parse(source.read_text())):
        if isinstance(node, ast.ImportFrom):
            imported.add(node.module)
        elif isinstance(node, ast.Import):
            imported.update(a.name for a in node.names)
    project = {m for m in imported if m.split(".")[0] in ("planner", "relopush_env", "agents", "scripts")}
    assert project <= {"planner.plans", "relopush_env.geometry", "relopush_env.scenario", "relopush_env.robot",
                       "relopush_env.config", "relopush_env.errors"}  # fmt: skip


# --------------------------------------------------------------------------------------------------- cli


@pytest.fixture
def files(tmp_path):
    sc, plan = two_box()
    return save_scenario(sc, tmp_path / "two.json"), save_plan(plan, tmp_path / "plan.json"), tmp_path


def test_cli_valid_plan_exit_0(files, capsys):
    sc_file, plan_file, _ = files
    assert main(["validate", str(sc_file), str(plan_file)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{plan_file}: valid: 5 steps, ")
    assert out[-1].startswith("recomputed metrics: push 1.6000 m, transit ")


def test_cli_invalid_plan_exit_1_lists_and_caps_violations(files, capsys):
    sc_file, plan_file, tmp = files
    data = json.loads(plan_file.read_text())
    for row in data["steps"][3]["path"][5:40:3]:  # 12 separate 2 mm sideways jogs on the arc transit
        row[0] -= 0.002 * math.sin(row[2])
        row[1] += 0.002 * math.cos(row[2])
    bad = tmp / "bad.json"
    bad.write_text(json.dumps(data))
    assert main(["validate", str(sc_file), str(bad), "--max-lines", "5"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{bad}: INVALID: ")
    listed = [line for line in out if line.startswith("  step 3, sample ")]
    assert len(listed) == 5
    assert all("[sideways]" in line for line in listed)
    assert any(line.startswith("  ... and ") and "more violation(s)" in line for line in out)
    assert "  [sideways]: " + RULES["sideways"] in out


def test_cli_bad_input_exit_2_one_line(files, tmp_path, capsys):
    sc_file, plan_file, _ = files
    broken = tmp_path / "broken.json"
    broken.write_text('{"scenario": "two",\n "steps": [}')
    tol = tmp_path / "tol.yaml"
    tol.write_text("nonsense: 1\n")
    cases = [
        ([str(sc_file), str(tmp_path / "missing.json")], "no such file"),
        ([str(sc_file), str(broken)], "invalid JSON at line 2, column"),
        (["boss-99#0", str(plan_file)], "unknown scenario target"),
        ([str(sc_file), str(plan_file), "--tolerance-file", str(tol)], "unknown key 'nonsense'"),
    ]
    for argv, text in cases:
        assert main(["validate", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, err
        assert err[0].startswith("relopush: error: ")
        assert text in err[0], err


def test_cli_tolerance_file_and_png(files, tmp_path, capsys):
    sc_file, plan_file, _ = files
    tol = tmp_path / "tol.yaml"
    tol.write_text("goal_m: 0.05\n")
    png = tmp_path / "plan.png"
    assert main(["validate", str(sc_file), str(plan_file), "--tolerance-file", str(tol), "--png", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {png}" in capsys.readouterr().out


def test_cli_failed_plan_and_bad_picture_name(tmp_path, files, capsys):
    sc_file, _, _ = files
    failed = save_plan(
        failed_plan("two", "boss", "no candidate left", 3.5, failure="dead_end"), tmp_path / "failed.json"
    )
    assert main(["validate", str(sc_file), str(failed)]) == 0
    assert "valid (failed plan: form only): 0 steps" in capsys.readouterr().out
    with pytest.raises(SystemExit) as info:  # argparse rejects the flag before anything runs
        main(["validate", str(sc_file), str(failed), "--png", str(tmp_path / "plan.jpg")])
    assert info.value.code == 2
    assert "expected a .png, .pdf or .svg file name" in capsys.readouterr().err


def test_plan_picture_draws_every_role_and_gear():
    from matplotlib.figure import Figure

    from relopush_env.render import ROLE_COLOURS, TRANSIT_REVERSE_COLOUR, draw_plan, plan_end_poses

    sc, plan = two_box()
    pre = prerelocation_plan()
    s = plan.steps[4]
    steps = [*pre.steps, *plan.steps[2:4], PushStep("b2", "relocation", s.path, s.object_start, s.object_end)]
    mixed = plan_of("two", steps)
    np.testing.assert_allclose(plan_end_poses(sc, mixed), sc.goal_poses(), atol=1e-9)
    ax = Figure().add_subplot()
    draw_plan(ax, sc, mixed)
    colours = [line.get_color() for line in ax.get_lines()]
    # Each push: its rear-axle path and its box trace in the role colour (and the prerelocation's end cross).
    assert colours.count(ROLE_COLOURS["delivery"]) == 2
    assert colours.count(ROLE_COLOURS["relocation"]) == 2
    assert colours.count(ROLE_COLOURS["prerelocation"]) == 3
    assert colours.count(TRANSIT_REVERSE_COLOUR) == 1
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"push: delivery", "push: prerelocation", "push: relocation", "transit forward", "transit reverse",
            "prerelocation end", "robot start"} <= set(labels)  # fmt: skip


def test_saved_plan_validates_like_the_original(files):
    _sc_file, plan_file, _ = files
    sc, plan = two_box()
    loaded = load_plan(plan_file)
    assert validate_plan(sc, loaded).recomputed == validate_plan(sc, plan).recomputed
