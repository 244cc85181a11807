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
# In rooms of 14 boxes or more (DESIGN 5.7, goal conflicts), each box still to deliver is asked alone in the
# room for its cheapest way home, and a box is charged 2 m per such way that crosses its goal: it is filled after
# them. Smaller rooms (every published family) keep the plain cost order, which solves them and pushes less there.
goal_conflict_m: 2.0
goal_conflict_min_boxes: 14
# A blocker that no straight push of its own clears (another box in its way, or where the robot would stand) is
# freed by relocating the nearest such box first, of the 3 nearest (DESIGN 5.6, chains of two). It only changes
# candidates that would otherwise fail for want of a relocation, which happens mostly in dense rooms.
blockers: {chain: 3}
