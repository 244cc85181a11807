# Evaluation family (never trained on) of the task-level policies: 10 to 12 boxes of 0.15 m in the BOSS room
# (4 x 5.2 m), goals along the walls and inside; gen-eval-6-8 with more boxes (the split rooms-10-12).
name: gen-eval-10-12
purpose: evaluation
seed: 551910
size: 1000
n_boxes: [10, 12]
rooms: [[4.0, 5.2]]
box_sizes: [[0.15, 0.15]]
goals: mixed
