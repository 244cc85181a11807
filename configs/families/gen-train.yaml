# Training family of the learned scorer, demonstrations and task-level policies: 4 to 16 boxes in rooms of several
# sizes, square and rectangular boxes, goals along the walls and inside. Never used for evaluation (its seed differs
# from every evaluation family's; tests/relopush_env/test_families.py checks it).
name: gen-train
purpose: training
seed: 917340
size: 100000
n_boxes: [4, 16]
rooms: [[4.0, 5.2], [3.5, 4.5], [5.0, 5.0], [4.5, 6.0], [6.0, 4.0]]
box_sizes: [[0.15, 0.15], [0.2, 0.2], [0.25, 0.12], [0.3, 0.15]]
goals: mixed
