# The dense-rooms scorer shipped as --scorer dense (agents/data/scorer-dense): the settings of scorer.yaml, trained on
# the choices the plans took (target: solution) in traces of dense-train and gen-train. See its README.
seed: 0
width: 32
heads: 4
layers: 2
dropout: 0.2
epochs: 20
batch_size: 64
learning_rate: 0.001
weight_decay: 0.01
validation_fraction: 0.2
nodes_per_trace: 40
candidate_weight: 1.0
cost_weight: 0.2
box_cost_weight: 1.0
box_order: choice  # rank boxes by the box head (choice: measured better); cost: by the box-cost head
target: solution  # the choice on the plan's path: where the search backtracked, the one it came back to
threads: 1
