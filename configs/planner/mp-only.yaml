# MP-only baseline: greedy order, every push planned by hybrid A* at r_push, forward only; no PT-graph, no
# prerelocation.
name: mp-only
algorithm: mp-only
time_limit_s: 120.0
