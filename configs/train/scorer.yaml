# The learned candidate scorer of boss-learned (agents/learning/scorer.py): a set model over the boxes of a search node,
# trained on search traces (relopush traces). See docs/guide/learned-scoring.rst.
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
target: first     # first: the planner's first choice at every node; solution: the choice on the plan's path
threads: 1
