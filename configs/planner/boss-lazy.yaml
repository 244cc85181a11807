# ReloPush-BOSS with lazy candidate construction (DESIGN 5.7): boxes are built in order of a lower bound of their
# candidate cost, and a node stops building once the cheapest known candidate beats every remaining bound. The
# same plans as building every box; the non-learned baseline of boss-learned. Since boss builds lazily too this is
# the same configuration as boss, kept under its name for the tables and guides that compare it.
name: boss-lazy
algorithm: pt-graph
search: dfs
prerelocation: {mode: seeded}
time_limit_s: 120.0
lazy: bounds
# A box whose goal lies across the cheapest way home of other boxes still to deliver (each alone in the room)
# is charged 2 m per such box (DESIGN 5.7, goal conflicts): in rooms of 16 to 24 boxes it is filled after them.
goal_conflict_m: 2.0
