# Evaluation family (never trained on) of the task-level policies: 6 to 8 boxes of 0.15 m in the BOSS room
# (4 x 5.2 m), goals along the walls and inside.
name: gen-eval-6-8
purpose: evaluation
seed: 551903
size: 1000
n_boxes: [6, 8]
rooms: [[4.0, 5.2]]
box_sizes: [[0.15, 0.15]]
goals: mixed
