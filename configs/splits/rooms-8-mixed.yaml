# Task-level split (docs/design.md 6d) where the choice of the next box matters: the first 100 rooms of gen-eval-8,
# 8 boxes in three rooms no training family has, square and rectangular boxes. On the BOSS room's splits the
# planner's own first choice solves most rooms; here it solves about half while boss solves nearly all
# (BENCHMARKS.md, "A split where the choice matters").
name: rooms-8-mixed
level: task
description: 8 boxes of three sizes (square and rectangular) in three unseen rooms, goals along the walls and inside; the planner's first choice fails on about half.
targets: [gen-eval-8#0:100]
