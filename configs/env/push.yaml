# relopush/Push-v0 (relopush_env.envs.push.PushEnvConfig). Keyword arguments of gymnasium.make override keys;
# physics is the nested `sim` mapping (defaults: configs/env/sim.yaml), e.g. sim: {floor_friction: 0.5}.
control_hz: 10.0            # actions per second (divides sim.physics_hz)
max_boxes: 16               # box slots of observation and goals (zero-padded)
scenario: boss-8            # family (drawn per reset), family#i, family#a:b, a file; null: use the generator
generator:                  # relopush_env.scenario.GeneratorConfig, used when scenario is null
  n_boxes: 4
reward_type: sparse         # sparse: -(fraction of boxes not at goal); dense: -(mean distance + w * mean yaw error)
goal_tol_xy: 0.03           # m (DESIGN section 2)
goal_tol_yaw: 0.10          # rad modulo the box symmetry; null ignores orientation
dense_yaw_weight: 0.1       # m per rad in the dense reward
terminate_on_failure: false # true: a stop by a wall or a jammed box ends the episode (then set a failure_penalty)
failure_penalty: 0.0        # subtracted from the reward of a step with a failure
detailed_info: false        # true: per-box goal errors and the reward terms in info
render_scale: 100.0         # pixels per metre
obs_type: state             # state (vectors), pixels (a top-down image and the goals) or pixels_agent_pos
observation_width: 96       # image columns of pixel observations (16-1024)
observation_height: 96      # image rows
