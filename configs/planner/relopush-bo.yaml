# Ablation ReloPush-BO: backtracking, prerelocations optimised from the uninformed start (the box where it is).
name: relopush-bo
algorithm: pt-graph
search: dfs
prerelocation: {mode: optimized}
time_limit_s: 120.0
