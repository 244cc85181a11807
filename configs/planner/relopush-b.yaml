# Ablation ReloPush-B: ReloPush with depth-first search and backtracking.
name: relopush-b
algorithm: pt-graph
search: dfs
prerelocation: {mode: straight}
time_limit_s: 120.0
