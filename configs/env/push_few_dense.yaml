# relopush/PushFewDense-v0 (relopush_env.envs.push_few.PushFewConfig): relopush/PushFew-v0 (push_few.yaml)
# with the dense reward, minus the mean distance of the boxes to their goals.
control_hz: 10.0
max_boxes: 3
reward_type: dense          # -(mean distance of the boxes to their goals, m) per step
goal_tol_xy: 0.05           # m
goal_tol_yaw: null          # orientation free; 0.1 (rad) asks for pose goals
dense_yaw_weight: 0.1
terminate_on_failure: false # a wall or a jam stops the car; the episode goes on
failure_penalty: 0.0
detailed_info: true         # per-box goal errors and the reward terms in info
render_scale: 100.0
obs_type: state             # or pixels, pixels_agent_pos (see push.yaml)
observation_width: 96
observation_height: 96
n_boxes: [1, 3]             # box count drawn uniformly per reset (the curriculum's levels, if set)
curriculum: null            # or {window: episodes, promote_at: success rate}: see push_few_curriculum.yaml
workspace: [0.0, 0.0, 4.0, 5.2]  # the BOSS room
box_size: [0.15, 0.15]
clearance: 0.3              # m, between box starts, between goals, and between a goal and another box's start
wall_margin: 0.2            # m, boxes, goals and the robot footprint from the walls
goal_distance: [0.3, 1.0]   # m, each goal from its box's start
robot_clearance: 0.3        # m, robot footprint from the boxes at the start (but the one it starts behind)
robot_start: behind         # behind the first box, heading at it, its goal ahead (as PushOne); free: anywhere
robot_gap: [0.02, 0.4]      # m, bumper to the first box's face at the start (behind)
robot_offset: 0.05          # m, robot across the push line (behind)
robot_heading_noise: 0.3    # rad, heading from the push direction (behind)
goal_spread: 0.25           # rad, the first box's goal direction from the push direction (behind)
robot_spec: mushr
max_attempts: 1000
