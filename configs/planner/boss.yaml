# ReloPush-BOSS (RA-L 2026), our default planner (DESIGN 5.8): cost-ordered DFS with backtracking, prerelocations
# found by optimisation seeded from Dubins path classification (goal-line seeds and a coarse (x, y, phi) grid),
# plus the cheapest straight slide of each box (prerelocation.straight_candidates: 1), which ReloPush would take.
# Boxes are built lazily in order of a lower bound of their cost (lazy: bounds, DESIGN 5.7): the same plans as
# building every box at every node, without the prerelocation searches of boxes whose bound is never reached.
name: boss
algorithm: pt-graph
search: dfs
prerelocation: {mode: seeded}
time_limit_s: 120.0
lazy: bounds
# A box whose goal lies across the cheapest way home of other boxes still to deliver (each alone in the room)
# is charged 2 m per such box (DESIGN 5.7, goal conflicts): in rooms of 16 to 24 boxes it is filled after them.
goal_conflict_m: 2.0
