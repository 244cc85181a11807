# Ablation ReloPush-BO: backtracking, prerelocations optimised from the uninformed start (the box where it is).
name: relopush-bo
search: dfs
prerelocation: {mode: optimized}
motion: pt_graph
time_limit_s: 120.0
