# Physical parameters of the push world (relopush_env.sim.SimConfig; see its module docstring). SI units.
physics_hz: 200.0          # physics substeps per second
box_mass: 0.5              # kg, every box (0.15 m squares in the benchmarks)
floor_friction: 0.4        # box-floor Coulomb coefficient
floor_model: limit_surface # force and torque coupled on the ellipsoidal limit surface (or: decoupled)
floor_torque_scale: 1.0    # factor on the uniform-pressure torque limit mu m g rho (rho = 0.383 s for a square)
bumper_friction: 0.6       # robot-box (box stays on the bumper on arcs of radius > 0.45 m / 0.6)
box_friction: 0.4          # box-box
wall_friction: 0.3         # box-wall
gravity: 9.81
iterations: 20
collision_slop: 0.0005     # m
collision_bias: 1.0e-6     # fraction of an overlap left after 1 s
wall_thickness: 1.0        # m
jam_depth: 0.001           # m: a box the car touches pressed this deep into a wall means a jam
max_penetration: 0.003     # m: any box contact this deep while the car moves means a jam (boxes in a chain)
rest_speed: 0.0001         # m/s
