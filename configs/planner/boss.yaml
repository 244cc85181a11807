# ReloPush-BOSS (RA-L 2026), our default planner (DESIGN 5.8): cost-ordered DFS with backtracking, prerelocations
# found by optimisation seeded from Dubins path classification (goal-line seeds and a coarse (x, y, phi) grid).
name: boss
search: dfs
prerelocation: seeded
motion: pt_graph
time_limit_s: 120.0
