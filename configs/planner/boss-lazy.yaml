# ReloPush-BOSS with lazy candidate construction (DESIGN 5.7): boxes are built in order of a lower bound of their
# candidate cost, and a node stops building once the cheapest known candidate beats every remaining bound. The
# same plans as boss; the non-learned baseline of boss-learned.
name: boss-lazy
algorithm: pt-graph
search: dfs
prerelocation: {mode: seeded}
time_limit_s: 120.0
lazy: bounds
