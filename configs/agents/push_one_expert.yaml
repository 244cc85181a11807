# The planner as the expert of relopush/PushOne-v0 (agents.demos.PushOneExpertConfig). Metres, radians, seconds.
# PushOne's goal is a position and its episodes last 50 steps (5 s), so the expert plans the one box with the goal
# orientation of the shortest push, short transits and brisk speed ramps (docs/guide/demonstrations.rst
# has the success rates of these settings).
planner: boss               # planner of the episode's plan (DESIGN 5.8)
time_limit_s: 10.0          # s planning budget (one box: a few hundredths of a second)
yaw_samples: 90             # goal orientations scored over the box symmetry for the shortest push
yaw_tries: 4                # orientations given to the planner at most, easiest first, until it finds a plan
transit:                    # planner.motion.transit.TransitConfig of the plan (the rest: its defaults)
  waypoint_shots: false     # the hybrid A* search: waypoint shots make long reverse-then-forward loops here
  approach_lengths: [0.1]   # m: a short forward run into the pre-push pose
  reverse_penalty: 1.0      # reversing costs what driving forward does: the shortest manoeuvre wins
  switch_penalty: 0.1       # m per gear change
expert:                     # agents.control.execution.ExpertConfig (the rest: its defaults, configs/agents/expert.yaml)
  tracking:
    accel: 3.0              # m/s^2 speed ramp-up (0.5 for multi-box plans, where boxes must not slide on)
    decel: 3.0              # m/s^2 braking (a box sliding on past the goal ends no PushOne episode badly)
