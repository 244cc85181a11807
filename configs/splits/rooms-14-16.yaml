# Task-level split (docs/design.md 6d): rooms-6-8 with more boxes, the first 100 rooms of gen-eval-14-16.
name: rooms-14-16
level: task
description: 14 to 16 boxes of 0.15 m in the BOSS room (4 x 5.2 m), goals along the walls and inside.
targets: [gen-eval-14-16#0:100]
