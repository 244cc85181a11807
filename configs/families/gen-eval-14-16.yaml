# Evaluation family (never trained on) of the task-level policies: 14 to 16 boxes of 0.15 m in the BOSS room
# (4 x 5.2 m), goals along the walls and inside; gen-eval-6-8 with more boxes (the split rooms-14-16).
name: gen-eval-14-16
purpose: evaluation
seed: 551914
size: 1000
n_boxes: [14, 16]
rooms: [[4.0, 5.2]]
box_sizes: [[0.15, 0.15]]
goals: mixed
