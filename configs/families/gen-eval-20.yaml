# Evaluation family (never trained on): 20 boxes in rooms other than the training rooms, square and rectangular
# boxes, goals along the walls and inside.
name: gen-eval-20
purpose: evaluation
seed: 284631
size: 1000
n_boxes: [20, 20]
rooms: [[4.2, 5.4], [5.5, 5.5], [3.8, 4.8]]
box_sizes: [[0.15, 0.15], [0.18, 0.18], [0.28, 0.14]]
goals: mixed
