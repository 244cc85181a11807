# Task-level split (docs/design.md 6d): the first 100 rooms of gen-eval-6-8, the box counts and the room the
# task-level policies train on (gen-train-6-8), drawn from a seed no training family uses.
name: rooms-6-8
level: task
description: 6 to 8 boxes of 0.15 m in the BOSS room (4 x 5.2 m), goals along the walls and inside.
targets: [gen-eval-6-8#0:100]
