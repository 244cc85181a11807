# MaskablePPO for the rooms-8-mixed split (BENCHMARKS.md, "A split where the choice matters"): trained on
# gen-train-8 (6 to 10 boxes, the rooms and box sizes of gen-train; none of gen-eval-8's), warm-started by cloning
# the order in which the planner's whole search delivers the boxes (bc_teacher: plan), not its first choice in
# each state: that is what planner-choice already does, and where it fails the search backtracked. The curve's
# rooms are gen-eval-8 rooms outside the split (#900 onwards).
env_kwargs: {scenario: "gen-train-8#0:1000"}
eval_scenarios: gen-eval-8#900:910
total_steps: 768
max_minutes: 120.0
seed: 0
n_steps: 256
batch_size: 64
n_epochs: 10
learning_rate: 0.0003
gamma: 0.99
ent_coef: 0.0
net_arch: [128, 128]
bc_episodes: 100
bc_epochs: 30
bc_teacher: plan
teacher_time_limit_s: 60.0
eval_every: 384
threads: 1
