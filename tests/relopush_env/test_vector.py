import sys

import gymnasium as gym
import numpy as np
import pytest
from helpers import DATA

import relopush_env  # registers the environments
from relopush_env.envs.vector import PushVectorEnv
from relopush_env.errors import ConfigError, EnvArgumentError


def sync_copies(env_id, n, **kwargs):
    return gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **kwargs)] * n)


@pytest.mark.parametrize(
    ("env_id", "kwargs", "workers"),
    [
        ("relopush/PushOne-v0", {}, 1),
        ("relopush/Push-v0", {"scenario": "boss-8", "max_episode_steps": 40}, 2),
        # Detailed infos (per-slot arrays, reward terms) and episodes of 1 - 3 boxes.
        ("relopush/PushFew-v0", {"max_episode_steps": 30, "failure_penalty": 0.5}, 1),
        # Images (uint8, (H, W, 3)) through the shared memory, with and without the robot state.
        ("relopush/PushOne-v0", {"obs_type": "pixels", "observation_width": 64}, 1),
        ("relopush/PushFew-v0", {"obs_type": "pixels_agent_pos", "max_episode_steps": 30}, 2),
    ],
)
def test_results_equal_those_of_sync_vector_env(env_id, kwargs, workers):
    n = 3
    fast, slow = PushVectorEnv(env_id, n, workers=workers, **kwargs), sync_copies(env_id, n, **kwargs)
    assert fast.observation_space == slow.observation_space
    assert fast.action_space == slow.action_space
    rng = np.random.default_rng(0)
    ends = 0
    try:
        for fo, so in zip(fast.reset(seed=7), slow.reset(seed=7), strict=True):
            assert_same(fo, so)
        for t in range(150):
            if t % 10 == 0:  # held for 1 s: the cars reach the walls
                actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
            f, s = fast.step(actions), slow.step(actions)
            for a, b in zip(f, s, strict=True):
                assert_same(a, b)
            ends += int(np.sum(f[2] | f[3]))
    finally:
        fast.close()
        slow.close()
    assert ends >= 3  # the comparison covered autoresets


def assert_same(a, b):
    if isinstance(a, dict):
        assert set(a) == set(b)
        for key in a:
            assert_same(a[key], b[key])
    else:
        assert a.dtype == b.dtype, (a.dtype, b.dtype)
        assert a.tolist() == b.tolist()


#: Keyword arguments of each id in the vector entry point test: a small Rearrange-v0 (two boxes, cached states).
SMALL = {"relopush/Rearrange-v0": {"scenario": str(DATA / "blocker.json"), "max_boxes": 4}}


def legal_actions(env_id, obs, n):
    """Every copy's first legal slot (Rearrange-v0), else the same action for every car."""
    if env_id == "relopush/Rearrange-v0":
        return np.array([int(np.flatnonzero(obs["realisable"][i])[0]) for i in range(n)])
    return np.tile(np.array([0.8, 0.3], dtype=np.float32), (n, 1))


@pytest.mark.parametrize("env_id", [r.id for r in relopush_env.ENVIRONMENTS])
def test_every_id_has_a_vector_entry_point_that_make_vec_uses_by_default(env_id):
    kwargs = SMALL.get(env_id, {})
    # Rearrange-v0's steps are planner calls: copies in processes (PushVectorEnv carries the push envs only).
    kind = gym.vector.AsyncVectorEnv if env_id == "relopush/Rearrange-v0" else PushVectorEnv
    n = 2
    made = [
        gym.make_vec(env_id, n, vectorization_mode="vector_entry_point", **kwargs),
        gym.make_vec(env_id, n, **kwargs),
    ]
    slow = gym.make_vec(env_id, n, vectorization_mode="sync", **kwargs)
    try:
        for envs in made:
            assert type(envs) is kind
            assert envs.spec.id == env_id
            assert envs.spec.max_episode_steps == gym.spec(env_id).max_episode_steps
        fast = made[0]
        # The copies are those of the id (the same observations and rewards as SyncVectorEnv of gym.make(env_id)).
        first, _ = fast.reset(seed=5)
        assert_same(first, slow.reset(seed=5)[0])
        actions = legal_actions(env_id, first, n)
        for a, b in zip(fast.step(actions)[:4], slow.step(actions)[:4], strict=True):
            assert_same(a, b)
    finally:
        for envs in [*made, slow]:
            envs.close()


def test_the_vector_entry_point_passes_push_vector_env_arguments():
    envs = gym.make_vec("relopush/PushOne-v0", 2, workers=0, spin_s=0.0, max_episode_steps=3)
    try:
        assert envs._workers == []  # every copy in this process
        envs.reset(seed=0)
        truncated = [envs.step(np.zeros((2, 2), dtype=np.float32))[3] for _ in range(3)]
        assert truncated[-1].all()
        assert not truncated[-2].any()
    finally:
        envs.close()


def test_observation_layouts_are_read_from_the_space_and_other_spaces_refused():
    from relopush_env.envs.vector import observation_layout

    space = gym.make("relopush/PushOne-v0", obs_type="pixels_agent_pos", observation_height=48).observation_space
    assert observation_layout(space) == {"achieved_goal": ((5,), "<f4"), "agent_pos": ((6,), "<f4"),
                                         "desired_goal": ((5,), "<f4"), "pixels": ((48, 96, 3), "|u1")}  # fmt: skip
    with pytest.raises(EnvArgumentError, match="Dict observation space"):
        observation_layout(gym.spaces.Box(0, 1, (3,)))
    with pytest.raises(EnvArgumentError, match="'mask' must be a Box"):
        observation_layout(gym.spaces.Dict({"mask": gym.spaces.Discrete(3)}))


def test_bad_arguments_are_refused():
    with pytest.raises(ConfigError, match="num_envs"):
        PushVectorEnv("relopush/PushOne-v0", 0)
    with pytest.raises(ConfigError, match="workers"):
        PushVectorEnv("relopush/PushOne-v0", 2, workers=2)
    envs = PushVectorEnv("relopush/PushOne-v0", 2, workers=0)
    envs.reset(seed=0)
    with pytest.raises(EnvArgumentError, match=r"shape \(2, 2\)"):
        envs.step(np.zeros(2))
    envs.close()


def test_a_bad_action_is_refused_before_any_copy_steps():
    envs = PushVectorEnv("relopush/PushOne-v0", 2, workers=1)
    envs.reset(seed=0)
    with pytest.raises(EnvArgumentError, match="copy 1 is not finite"):
        envs.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    again, *_ = envs.step(np.zeros((2, 2)))
    assert envs.observation_space.contains(again)
    envs.close()


def test_errors_of_the_caller_and_of_a_worker_are_raised_in_the_caller(monkeypatch):
    from relopush_env.envs import vector
    from relopush_env.errors import ScenarioError

    envs = PushVectorEnv("relopush/PushOne-v0", 2, workers=1)
    envs.reset(seed=0)
    with pytest.raises(ScenarioError, match="no-such-family"):
        envs.reset(options={"scenario": "no-such-family"})
    envs.step(np.zeros((2, 2)))  # the workers' replies of the failed reset were read
    envs.close()

    def failing_step(self):
        if 1 in self.indices:
            raise ValueError("copy 1 broke")
        return {}

    monkeypatch.setattr(vector._Share, "step", failing_step)
    envs = PushVectorEnv("relopush/PushOne-v0", 2, workers=1, context="fork")  # the worker inherits the patch
    envs.reset(seed=0)
    with pytest.raises(RuntimeError, match=r"(?s)a worker failed.*copy 1 broke"):
        envs.step(np.zeros((2, 2)))
    envs.close()
    with pytest.raises(gym.error.ClosedEnvironmentError):
        envs.step(np.zeros((2, 2)))


@pytest.mark.parametrize(("context", "spin_s"), [("spawn", 0.0), ("fork", 0.05)])
def test_start_methods_and_polling_give_the_same_results(context, spin_s):
    n = 2
    fast = PushVectorEnv("relopush/PushOne-v0", n, workers=1, context=context, spin_s=spin_s)
    slow = sync_copies("relopush/PushOne-v0", n)
    actions = np.random.default_rng(1).uniform(-1, 1, (60, n, 2))
    try:
        for f, s in zip(fast.reset(seed=3), slow.reset(seed=3), strict=True):
            assert_same(f, s)
        for a in actions:
            for f, s in zip(fast.step(a), slow.step(a), strict=True):
                assert_same(f, s)
    finally:
        fast.close()
        slow.close()


def test_polling_is_refused_out_of_range():
    with pytest.raises(ConfigError, match=r"spin_s.*-1"):
        PushVectorEnv("relopush/PushOne-v0", 2, workers=1, spin_s=-1)


@pytest.mark.parametrize("call", ["step", "reset"])
def test_a_worker_that_died_is_reported_by_the_next_call(call):
    import multiprocessing
    import os
    import signal

    before = set(multiprocessing.active_children())
    envs = PushVectorEnv("relopush/PushOne-v0", 2, workers=1)
    (worker,) = set(multiprocessing.active_children()) - before
    envs.reset(seed=0)
    os.kill(worker.pid, signal.SIGKILL)
    worker.join()
    with pytest.raises(RuntimeError, match=rf"a worker failed:\nworker process {worker.pid} exited with code -9"):
        envs.step(np.zeros((2, 2))) if call == "step" else envs.reset(seed=1)
    envs.close()


def test_an_environment_that_is_not_a_push_environment_is_refused():
    import multiprocessing

    before = set(multiprocessing.active_children())
    with pytest.raises(ConfigError, match=r"relopush/Rearrange-v0 is not a push environment"):
        PushVectorEnv("relopush/Rearrange-v0", 2, scenario=str(DATA / "blocker.json"), max_boxes=4)
    assert set(multiprocessing.active_children()) == before


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads process states from /proc")
def test_workers_end_when_their_caller_dies_without_closing_them(tmp_path):
    import subprocess
    import time

    script = (
        "import multiprocessing, os\n"
        "from relopush_env.envs.vector import PushVectorEnv\n"
        "envs = PushVectorEnv('relopush/PushOne-v0', 3, workers=2)\n"
        "envs.reset(seed=0)\n"
        "print(*[p.pid for p in multiprocessing.active_children()], flush=True)\n"
        "os._exit(0)\n"  # no atexit: the daemon workers are not terminated for it
    )
    out = tmp_path / "pids"  # a file, not a pipe: the orphaned workers hold the caller's output open
    with out.open("w") as f:
        subprocess.run([sys.executable, "-c", script], stdout=f, check=True, timeout=120)
    pids = [int(p) for p in out.read_text().split()]
    assert len(pids) == 2

    def running(pid):
        try:
            with open(f"/proc/{pid}/stat") as f:
                return f.read().rsplit(")", 1)[1].split()[0] != "Z"
        except FileNotFoundError:
            return False

    deadline = time.monotonic() + 30  # a liveness bound, not a speed assertion: they check every 0.1 s
    while any(map(running, pids)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(map(running, pids))


def test_the_number_of_copies_is_bounded():
    from relopush_env.envs.vector import MAX_COPIES

    with pytest.raises(ConfigError, match=rf"num_envs must be an integer in \[1, {MAX_COPIES}\], got {10**20}$"):
        PushVectorEnv("relopush/Push-v0", num_envs=10**20)
