# ReloPush (ICRA 2025): greedy (first feasible candidate, no backtracking), straight-line prerelocations.
name: relopush
search: greedy
prerelocation: {mode: straight}
motion: pt_graph
time_limit_s: 120.0
