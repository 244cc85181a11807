# MaskablePPO for the rooms-8-mixed split (BENCHMARKS.md, "A split where the choice matters"): trained on
# gen-train-8 (6 to 10 boxes, the rooms and box sizes of gen-train; none of gen-eval-8's). The slot scorer
# (policy: slots) scores every slot alike from its box's features and relations; the warm start clones the greedy
# choice with boss's goal-conflict charge (bc_teacher: conflict-choice), a choice the observation's relations
# determine. Cloning the delivery order of boss's whole search (bc_teacher: plan) taught no more than the plain
# greedy choice, with either network. The curve's rooms are gen-eval-8 rooms outside the split (#900 onwards).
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
teacher_time_limit_s: 60.0
eval_every: 384
threads: 1
