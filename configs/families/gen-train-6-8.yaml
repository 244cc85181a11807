# Training family of the task-level policies (relopush/Rearrange-v0): 6 to 8 boxes of 0.15 m in the BOSS room,
# goals along the walls and inside. Disjoint from gen-eval-6-8 by seed.
name: gen-train-6-8
purpose: training
seed: 330187
size: 100000
n_boxes: [6, 8]
rooms: [[4.0, 5.2]]
box_sizes: [[0.15, 0.15]]
goals: mixed
