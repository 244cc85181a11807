# Task-level split (docs/design.md 6d): rooms-6-8 with more boxes, the first 100 rooms of gen-eval-10-12.
name: rooms-10-12
level: task
description: 10 to 12 boxes of 0.15 m in the BOSS room (4 x 5.2 m), goals along the walls and inside.
targets: [gen-eval-10-12#0:100]
