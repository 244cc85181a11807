"""Bit-for-bit regression of the physics: hashes of long env runs recorded from the reference implementation.

Every run steps an environment through resets, wall stops, jams and pushing contact and hashes, after every step,
the observation, the reward, ``terminated`` / ``truncated``, the info, the world state at full precision (robot
pose and twist, box poses and velocities, time) and the drive report (contacts by box, stop, distance). A faster
:meth:`relopush_env.sim.PushWorld.drive` must reproduce these hashes exactly; a change that alters the physics on
purpose re-records them (``python tests/relopush_env/test_trajectory_hashes.py`` prints the current ones) and says
why in its commit.

The hashes hold for the Pymunk (Chipmunk) build, the numpy version and the processor architecture they were
recorded with (``RECORDED_WITH``): another build may round differently. constraints.txt pins those versions, so the
comparison always runs where the project is installed as documented; in an environment of other versions it fails
and says so (it never skips). On another processor architecture the comparison is skipped with the reason in the
summary; ``tests/relopush_env/test_sim.py`` compares the dormant-box solver with the plain one on any machine.
"""

from __future__ import annotations

import hashlib
import json
import math
import platform
from dataclasses import dataclass, field
from importlib.metadata import version
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import relopush_env  # noqa: F401  (registers the environments)
from relopush_env.envs.push import BOX_OBS, ROBOT_OBS
from relopush_env.geometry import Pose
from relopush_env.robot import load_robot_spec
from relopush_env.scenario import Box, Goal, RobotStart, Scenario, Workspace

SPEC = load_robot_spec("mushr")
#: The Pymunk and numpy versions and the processor architecture the hashes were recorded with.
RECORDED_WITH = {"pymunk": "7.4.0", "numpy": "2.4.6", "machine": "x86_64"}


@dataclass
class Tally:
    """What a run went through (so that a hash covers the events it is meant to)."""

    steps: int = 0
    resets: int = 0
    truncations: int = 0
    events: dict[str, int] = field(default_factory=dict)

    def count(self, info: dict[str, Any]) -> None:
        for key in ("bumper_box", "body_box", "box_wall", "box_box"):
            if info[key]:
                self.events[key] = self.events.get(key, 0) + 1
        if info["stop"]:
            self.events[info["stop"]] = self.events.get(info["stop"], 0) + 1


def _update(h: Any, env: gym.Env[Any, Any], obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
    for key in sorted(obs):
        h.update(key.encode())
        h.update(np.ascontiguousarray(obs[key]).tobytes())
    h.update(json.dumps(info, sort_keys=True).encode())
    world = env.unwrapped.world
    state = world.snapshot()
    for a in (state.robot_pose, state.robot_twist, state.box_poses, state.box_velocities):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(np.float64(state.time).tobytes())
    report = env.unwrapped.last_report
    if report is not None:
        c = report.contacts
        h.update(repr((c.bumper_box, c.body_box, c.robot_wall, c.box_wall, c.box_box, c.max_depth)).encode())
        h.update(repr((report.stop, report.speed, report.steer, report.distance, report.substeps)).encode())


class Seeker:
    """A closed-loop policy that meets boxes: it steers at a box slot (a new one every ``switch`` steps), drives
    through it, and reverses for a while after the car was stopped."""

    def __init__(self, steps: int, switch: int = 40) -> None:
        self.steps = steps
        self.switch = switch

    def __len__(self) -> int:
        return self.steps

    def actions(self, first: dict[str, np.ndarray]) -> Any:
        obs = first
        back = 0
        for t in range(self.steps):
            slots = obs["observation"][ROBOT_OBS:].reshape(-1, BOX_OBS)
            real = np.flatnonzero(slots[:, 9] > 0.5)
            target = slots[real[(t // self.switch) % len(real)]]
            bearing = math.atan2(float(target[5]), float(target[4]))
            if back > 0:
                back -= 1
                a = np.array([-1.0, -0.5 * math.copysign(1.0, bearing)], dtype=np.float32)
            else:
                a = np.array([1.0 if abs(bearing) < 1.2 else 0.4, np.clip(2.0 * bearing, -1.0, 1.0)], dtype=np.float32)
            obs, info = yield a
            if info["stop"]:
                back = 6


def run_hash(env_id: str, kwargs: dict[str, Any], seed: int, policy: Any, options: Any = None) -> tuple[str, Tally]:
    """Step the actions of ``policy`` (an array, or a :class:`Seeker`) from ``reset(seed)``, resetting at episode
    ends; the hash of everything seen."""
    env = gym.make(env_id, **kwargs)
    h = hashlib.sha256()
    tally = Tally()
    reset_options = {"scenario": options} if options is not None else None
    obs, info = env.reset(seed=seed, options=reset_options)
    _update(h, env, obs, info)
    closed_loop = isinstance(policy, Seeker)
    source = policy.actions(obs) if closed_loop else iter(policy)
    a = next(source)
    while True:
        obs, reward, terminated, truncated, info = env.step(a)
        tally.steps += 1
        tally.count(info)
        _update(h, env, obs, info)
        h.update(np.float64(reward).tobytes())
        h.update(bytes([bool(terminated), bool(truncated)]))
        if terminated or truncated:
            tally.resets += 1
            tally.truncations += bool(truncated)
            obs, info = env.reset(options=reset_options)
            h.update(b"reset")
            _update(h, env, obs, info)
        try:
            a = source.send((obs, info)) if closed_loop else next(source)
        except StopIteration:
            break
    env.close()
    return h.hexdigest(), tally


def held_random_actions(seed: int, steps: int, forward: float = 0.0) -> np.ndarray:
    """Random actions each held for 1 - 15 steps (a random walk that travels, so it meets boxes and walls)."""
    rng = np.random.default_rng(seed)
    out = np.empty((steps, 2), dtype=np.float32)
    i = 0
    while i < steps:
        a = rng.uniform(-1.0, 1.0, 2)
        a[0] = min(1.0, a[0] + forward)
        hold = int(rng.integers(1, 16))
        out[i : i + hold] = a
        i += hold
    return out


def iid_random_actions(seed: int, steps: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, 2)).astype(np.float32)


def jam_scenario() -> Scenario:
    """A box on the bumper 0.7 m from the east wall, a chain of two boxes beside it, one box in a corner."""
    ws = Workspace(0.0, 0.0, 2.5, 2.5)
    robot = (1.0, 1.0, 0.0)
    d = SPEC.contact_offset(0.075)
    boxes = (
        Box("a", Pose(robot[0] + d, 1.0, 0.0)),
        Box("b", Pose(1.45, 1.6, 0.0)),
        Box("c", Pose(1.62, 1.6, 0.1)),
        Box("d", Pose(2.3, 2.3, 0.0)),
    )
    goals = tuple(Goal(b.id, Pose(0.3 + 0.4 * i, 2.2, 0.0)) for i, b in enumerate(boxes))
    return Scenario("jam", ws, RobotStart(Pose(*robot)), boxes, goals)


def scripted_actions() -> np.ndarray:
    """Push box a into the wall (a jam), back off, turn, push the chain b-c into the wall, swing into d's corner."""
    plan = [
        ((1.0, 0.0), 30),  # straight into the east wall with box a: jam
        ((-1.0, 0.0), 8),
        ((0.0, 0.0), 5),  # wait: the squeezed box is pushed back out
        ((-1.0, 1.0), 12),  # reverse while turning
        ((1.0, -1.0), 12),
        ((1.0, 0.3), 25),
        ((0.8, 0.0), 25),
        ((-1.0, -0.5), 10),
        ((1.0, 1.0), 30),
        ((0.5, -1.0), 30),
        ((-0.6, 0.2), 20),
        ((1.0, 0.0), 40),
    ]
    return np.array([a for a, n in plan for _ in range(n)], dtype=np.float32)


#: name -> (env id, make kwargs, seed, actions or closed-loop policy, reset option scenario).
RUNS: dict[str, tuple[str, dict[str, Any], int, Any, Any]] = {
    # terminate_on_failure was the default of Push-v0 when these were recorded.
    "push-boss8-held": ("relopush/Push-v0", {"terminate_on_failure": True}, 0, held_random_actions(100, 600), None),
    "push-boss8-iid": ("relopush/Push-v0", {"terminate_on_failure": True}, 2, iid_random_actions(102, 300), None),
    "push-boss8-seeker": ("relopush/Push-v0", {"terminate_on_failure": False}, 1, Seeker(800), None),
    "push-boss13-seeker-dense": ("relopush/Push-v0", {"scenario": "boss-13", "terminate_on_failure": False,
                                 "reward_type": "dense", "failure_penalty": 0.5}, 3, Seeker(800, 60), None),
    "push-generated": ("relopush/Push-v0", {"scenario": None, "generator": {"n_boxes": 3},
                       "terminate_on_failure": True}, 4, held_random_actions(104, 400, 0.2), None),
    "push-one-held": ("relopush/PushOne-v0", {}, 5, held_random_actions(105, 500, 0.5), None),
    "push-one-iid": ("relopush/PushOne-v0", {"reward_type": "dense"}, 6, iid_random_actions(106, 300), None),
    "push-scripted-jams": ("relopush/Push-v0", {"terminate_on_failure": False, "failure_penalty": 1.0}, 7,
                           scripted_actions(), jam_scenario()),
}  # fmt: skip

RECORDED: dict[str, str] = {
    "push-boss8-held": "04a206e37ac3f931e12f68822c86711f8e4b3259cc507f792597fc6f1a85bb37",
    "push-boss8-iid": "44d6a6440dadb9d3ed10ec8fa46b7f93e012458a58982b3c4a58d48e05d0effd",
    "push-boss8-seeker": "8d873601eaafc3cb449656170f75b888348d1329603a745695f4c62cd7e786ff",
    "push-boss13-seeker-dense": "d0d9e9e152d458ca5077eb404a635a58d000af7650c0b4b2d6a637fc471856b6",
    "push-generated": "6fd62639b083af7473957d6b1dfde75a387926f83b17892b5348d755ca8266ae",
    "push-one-held": "4ab600933ee1cbe7b7174a3f55e4ac14f3d89669e7d907cf7c4b4d87e6485e0b",
    "push-one-iid": "374ec4cdec99e0af039b961b86a525d60ac9c3496f4a96eb1083482193750c5f",
    "push-scripted-jams": "d07831ae1d9c558466422ae31c2cbfebb3308740a7cd9e5e821317962586ba36",
}


@pytest.fixture(scope="module")
def results() -> dict[str, tuple[str, Tally]]:
    return {name: run_hash(env_id, kw, seed, actions, opt) for name, (env_id, kw, seed, actions, opt) in RUNS.items()}


def test_runs_cover_resets_wall_stops_jams_and_pushing(results):
    total = Tally()
    for _, tally in results.values():
        total.steps += tally.steps
        total.resets += tally.resets
        total.truncations += tally.truncations
        for key, n in tally.events.items():
            total.events[key] = total.events.get(key, 0) + n
    assert total.steps >= 3900
    assert total.resets >= 10
    assert total.truncations >= 5
    for event in ("bumper_box", "body_box", "box_wall", "box_box", "robot_wall", "jam"):
        assert total.events.get(event, 0) >= 3, (event, total.events)
    scripted = results["push-scripted-jams"][1].events
    assert scripted.get("jam", 0) >= 2
    assert scripted.get("bumper_box", 0) >= 20


@pytest.mark.parametrize("name", sorted(RUNS))
def test_trajectory_hash_matches_the_recorded_one(results, name):
    if platform.machine() != RECORDED_WITH["machine"]:
        pytest.skip(f"hashes recorded on {RECORDED_WITH['machine']}, this is {platform.machine()}")
    here = {"pymunk": version("pymunk"), "numpy": version("numpy"), "machine": platform.machine()}
    assert here == RECORDED_WITH, "install with -c constraints.txt, or re-record the hashes for these versions"
    assert results[name][0] == RECORDED[name]


def test_a_changed_step_changes_the_hash():
    env_id, kw, seed, actions, opt = RUNS["push-one-iid"]
    nudged = actions.copy()
    nudged[100, 0] = np.nextafter(nudged[100, 0], np.float32(2.0))
    assert run_hash(env_id, kw, seed, nudged[:150], opt)[0] != run_hash(env_id, kw, seed, actions[:150], opt)[0]


if __name__ == "__main__":
    for run_name, (run_env, run_kw, run_seed, run_actions, run_opt) in RUNS.items():
        digest, seen = run_hash(run_env, run_kw, run_seed, run_actions, run_opt)
        print(f"    {run_name!r}: {digest!r},  # {seen}")
