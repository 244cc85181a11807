# MuSHR 1/10 car, the robot of the ReloPush papers (DESIGN section 2). Metres, radians, m/s.
name: mushr
wheelbase: 0.29
width: 0.285
rear_overhang: 0.12
front_overhang: 0.375
steer_limit_free: 0.28    # r_free = 0.29 / tan(0.28) = 1.01 m
steer_limit_push: 0.20    # r_push = 0.29 / tan(0.20) = 1.43 m
prepush_distance: 0.46    # box centre to rear axle before contact (contact at 0.45 for a 0.15 m box)
nominal_box_half: 0.075
speed_push: 0.28
speed_forward: 0.35
speed_reverse: 0.30
