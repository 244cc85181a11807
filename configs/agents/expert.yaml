# The planner as an expert in physics (agents.control.expert.ExpertConfig). Metres, radians, seconds.
tracking:                   # agents.control.tracking.TrackerConfig: rear-wheel feedback path tracker
  k_heading: 3.0            # 1/m, curvature per radian of heading error
  k_lateral: 2.25           # 1/m^2, curvature per metre of offset (k_heading^2 / 4: critically damped)
  accel: 0.5                # m/s^2, speed ramp-up from rest
  decel: 0.5                # m/s^2, braking towards the end of a segment (a pushed box slides on v^2 / 2 mu g)
  arrive_tol: 0.0005        # m left along a segment when it counts as driven
  max_steps_factor: 3.0     # commands per segment at most: this times its nominal driving time
drift_tol_xy: 0.015         # m: a box this far from where the plan expects it (not at a goal) triggers a replan
drift_tol_yaw: 0.10         # rad, modulo the box symmetry
slip_abort_xy: 0.06         # m: a pushed box this far across the bumper from the plan (of 0.0675 m of margin) ends the push
slip_abort_yaw: 0.35        # rad: a box turning this far on the bumper (the flat bumper aligns it) ends the push
contact_gap_m: 0.002        # m: a pushed box this far ahead of the bumper without contact has left it
retreat_m: 0.15             # m backed off along the last path before replanning
clearance_m: 0.01           # m to every box the robot needs before replanning
settle_s: 2.0               # s: longest wait for the boxes to come to rest before judging or replanning
rest_speed: 0.001           # m/s (and rad/s): a box slower than this is at rest
replan: true                # replan from the physical state when boxes drift
max_replans: 3              # replans per execution; then the current plan runs open loop to its end
planner: boss               # planner of the replans (DESIGN 5.8)
replan_time_limit_s: 120.0  # s planning budget of each replan (the published budget, DESIGN 5.7)
