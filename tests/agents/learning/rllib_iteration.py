"""One PPO iteration with action masking on a local Ray, run as a process of its own by ``test_rllib.py``.

``python rllib_iteration.py SCENARIO ENV_RUNNERS`` prints one JSON line: what a Ray worker process saw when it
made the wrapper from its class (as RLlib's remote env runners do), and the figures of the training iteration.
A process of its own, so that Ray's threads and processes never share the test process (later tests fork).
"""

import json
import sys

import ray

from agents.learning.rllib import RLlibRearrangeEnv, masked_ppo_config
from scripts.ray_backend import local_options


def first_mask(env_class: type[RLlibRearrangeEnv], env_config: dict[str, object]) -> list[float]:
    """In a Ray worker: the first observation's action mask of the class made from its config."""
    obs, _ = env_class(env_config).reset(seed=0)
    return [float(v) for v in obs["action_mask"]]


def main(scenario: str, env_runners: int) -> None:
    env_config = {"scenario": scenario, "max_boxes": 4}
    ray.init(num_cpus=2, **local_options())
    try:
        # The class travels by reference: the worker imports agents.learning.rllib, which registers the ids.
        mask = ray.get(ray.remote(num_cpus=1)(first_mask).remote(RLlibRearrangeEnv, env_config))
        config = (
            masked_ppo_config(env_config)
            .env_runners(num_env_runners=env_runners, num_envs_per_env_runner=1)
            .learners(num_learners=0)
            .training(train_batch_size_per_learner=64, minibatch_size=32, num_epochs=1)
            .rl_module(model_config={"fcnet_hiddens": [16], "head_fcnet_hiddens": [16]})
            .debugging(seed=0)
        )
        algo = config.build_algo()
        try:
            result = algo.train()
        finally:
            algo.stop()
    finally:
        ray.shutdown()
    runners = result["env_runners"]
    print(
        json.dumps(
            {
                "worker_mask": mask,
                "steps_sampled": int(runners["num_env_steps_sampled"]),
                "episodes": int(runners["num_episodes"]),
                "return_min": float(runners["episode_return_min"]),
                "steps_trained": int(result["learners"]["default_policy"]["num_module_steps_trained"]),
            }
        )
    )


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]))
