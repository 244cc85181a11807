# rearrange-mixed.yaml with a teacher that waits more for goal conflicts (BENCHMARKS.md, "A teacher that charges
# 4 m per goal conflict"): the same greedy choice with 4 m per other box whose way home sweeps over a box's goal,
# where rearrange-mixed.yaml takes boss's 2 m. On the first 37 rooms of rooms-8-mixed, 4 m, 8 m and "fewest
# conflicts first" solved the same 29 rooms, 2 m 26.
env_kwargs: {scenario: "gen-train-8#0:1000"}
eval_scenarios: gen-eval-8#900:910
total_steps: 384
max_minutes: 120.0
seed: 0
n_steps: 256
batch_size: 64
n_epochs: 10
learning_rate: 0.0003
gamma: 0.99
ent_coef: 0.0
policy: slots
net_arch: [64, 64]
bc_episodes: 150
bc_epochs: 60
bc_teacher: conflict-choice
teacher_charge_m: 4.0
teacher_time_limit_s: 60.0
eval_every: 384
threads: 1
