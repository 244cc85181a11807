# Witnessed evaluation family (never trained on): 20 boxes, square and rectangular, in rooms of 4 x 5.2 m to
# 6 x 6 m. The goals are where a random sequence of valid pushes with the planner's motion model leaves the boxes
# (docs/design.md 3.7), so every instance has a witness plan and a planner that fails fails by its own fault.
# Shipped in relopush_env/data/families/dense-20.json.gz: relopush families generate dense-20.
name: dense-20
purpose: evaluation
seed: 610020
size: 100
n_boxes: [20, 20]
rooms: [[4.0, 5.2], [4.5, 5.5], [5.2, 4.4], [5.5, 5.5], [6.0, 6.0]]
box_sizes: [[0.15, 0.15], [0.18, 0.18], [0.28, 0.14]]
witness:
  twice: 0.3
  straight: 0.4
  vacated: 0.5
  push_length: [0.3, 2.0]
  min_displacement: 0.4
  goal_gap: 0.2
  min_enabled: 1
