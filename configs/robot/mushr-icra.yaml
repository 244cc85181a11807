# MuSHR as parameterised in the ReloPush (ICRA 2025) experiments, for the icra-* benchmark families.
name: mushr-icra
wheelbase: 0.29
width: 0.285
rear_overhang: 0.12
front_overhang: 0.375
steer_limit_free: 0.28    # r_free = 1.01 m
steer_limit_push: 0.185   # r_push = 0.29 / tan(0.185) = 1.55 m
prepush_distance: 0.625
nominal_box_half: 0.075
speed_push: 0.28
speed_forward: 0.35
speed_reverse: 0.30
