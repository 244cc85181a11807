# Ablation ReloPush-B: ReloPush with depth-first search and backtracking.
name: relopush-b
search: dfs
prerelocation: {mode: straight}
motion: pt_graph
time_limit_s: 120.0
