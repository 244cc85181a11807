# ReloPush (ICRA 2025): greedy (first feasible candidate, no backtracking), straight-line prerelocations.
name: relopush
algorithm: pt-graph
search: greedy
prerelocation: {mode: straight}
time_limit_s: 120.0
