# MaskablePPO on relopush/Rearrange-v0 (agents/learning/task_policy.py), warm-started by cloning the planner's choices.
# Training instances: the pool of env_kwargs (configs/env/rearrange.yaml by default: gen-train-6-8#0:64); the
# evaluations use instances never trained on. These are the settings of run 2 in BENCHMARKS.md ("Planners and
# policies"): one cloned episode per training instance, then a short PPO phase (about 6 minutes on 2 cores).
env_kwargs: {}
eval_scenarios: gen-eval-6-8#0:5
total_steps: 256
max_minutes: 120.0
seed: 0
n_steps: 128
batch_size: 64
n_epochs: 10
learning_rate: 0.0003
gamma: 0.99
ent_coef: 0.01
net_arch: [128, 128]
bc_episodes: 64
bc_epochs: 30
eval_every: 256
threads: 1
