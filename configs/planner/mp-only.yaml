# MP-only baseline: greedy order, every push planned by hybrid A* at r_push, forward only; no PT-graph, no
# prerelocation.
name: mp-only
search: greedy
prerelocation: {mode: none}
motion: hybrid_astar
time_limit_s: 120.0
