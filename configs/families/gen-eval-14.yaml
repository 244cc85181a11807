# Evaluation family (never trained on): 14 boxes in rooms other than the training rooms, square and rectangular
# boxes, goals along the walls and inside.
name: gen-eval-14
purpose: evaluation
seed: 284625
size: 1000
n_boxes: [14, 14]
rooms: [[4.2, 5.4], [5.5, 5.5], [3.8, 4.8]]
box_sizes: [[0.15, 0.15], [0.18, 0.18], [0.28, 0.14]]
goals: mixed
