# plRS-Push, the paper's literature baseline: Krontiris and Bekris' non-monotone rearrangement search (plRS, RSS
# 2015) adapted to a pushing car. Depth-first search over box orders, each box pushed directly to its goal (a
# Dubins push at r_push); a box in the way is first pushed to a buffer pose off the blocked path (recursively
# clearing its own blockers); delivered boxes never move again. No prerelocation.
name: plrs-push
algorithm: plrs
time_limit_s: 120.0
