# Training family of the task-level policies for rooms-8-mixed (docs/guide/task-level.rst): 6 to 10 boxes in the
# rooms and box sizes of gen-train (square and rectangular boxes), goals along the walls and inside. No room or box
# size of gen-eval-8 is among them; disjoint from every evaluation family by seed.
name: gen-train-8
purpose: training
seed: 552871
size: 100000
n_boxes: [6, 10]
rooms: [[4.0, 5.2], [3.5, 4.5], [5.0, 5.0], [4.5, 6.0], [6.0, 4.0]]
box_sizes: [[0.15, 0.15], [0.2, 0.2], [0.25, 0.12], [0.3, 0.15]]
goals: mixed
