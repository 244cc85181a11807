# relopush/Rearrange-v0 (agents.rearrange.RearrangeConfig): the planner's choice of the next box as an env.
scenario: gen-train-6-8#0:64  # instance pool (a target); episodes draw from it with the env's generator
max_boxes: 16                 # action and observation slots
planner: boss                 # the planner whose candidates realise the choices
execution: analytic           # analytic (planner states) or physics (macro steps driven by the expert)
length_scale: 0.02            # reward per metre driven
transit_weight: 0.5           # a metre of transit counts half a metre of pushing
success_bonus: 1.0
dead_end_penalty: 1.0
time_limit_s: 60.0            # planning budget of one state's options, seconds
planning: fresh               # fresh (each state alone, an exact mask) or episode (one search per episode, ~2.5x faster)
cache_mb: 64                  # memory kept between states (planning caches, options), MB; 0: none
