# Task-level split (docs/design.md 6d): the 100 witnessed rooms of dense-24, each with a plan the validator accepts
# (its witness), so that every failure is the agent's.
name: dense-24
level: task
description: 24 boxes (square and rectangular) in rooms of 4 x 5.2 m to 6 x 6 m, goals made by valid pushes (witnessed).
targets: [dense-24]
