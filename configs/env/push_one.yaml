# relopush/PushOne-v0 (relopush_env.envs.push_one.PushOneConfig): one box, position goal, fresh placement per reset.
control_hz: 10.0
max_boxes: 1
reward_type: sparse         # -1 per step until the box is at the goal, then 0
goal_tol_xy: 0.05           # m
goal_tol_yaw: null          # orientation free
dense_yaw_weight: 0.1
terminate_on_failure: false # a wall stops the car; the episode goes on
failure_penalty: 0.0
detailed_info: false        # true: per-box goal errors and the reward terms in info
render_scale: 100.0
obs_type: state             # or pixels, pixels_agent_pos (see push.yaml)
observation_width: 96
observation_height: 96
workspace: [0.0, 0.0, 3.0, 3.0]
box_size: [0.15, 0.15]
wall_margin: 0.2            # m, box, goal and robot footprint from the walls
robot_gap: [0.02, 0.4]      # m, bumper to the box face at the start
robot_offset: 0.05          # m, robot across the push line
robot_heading_noise: 0.3    # rad
goal_distance: [0.3, 0.8]   # m, goal from the box start
goal_spread: 0.25           # rad, goal direction from the push direction
robot_spec: mushr
max_attempts: 1000
