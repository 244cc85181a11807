# ReloPush-BOSS (RA-L 2026), our default planner (DESIGN 5.8): cost-ordered DFS with backtracking, prerelocations
# found by optimisation seeded from Dubins path classification (goal-line seeds and a coarse (x, y, phi) grid),
# plus the cheapest straight slide of each box (prerelocation.straight_candidates: 1), which ReloPush would take.
name: boss
algorithm: pt-graph
search: dfs
prerelocation: {mode: seeded}
time_limit_s: 120.0
