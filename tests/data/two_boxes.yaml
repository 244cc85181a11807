name: two-boxes
workspace: {x_min: 0.0, y_min: 0.0, x_max: 4.0, y_max: 5.2}
robot: {pose: [0.5, 0.4, 0.0]}
objects:
  - {id: a, pose: [1.0, 2.0, 0.3]}
  - {id: b, pose: [2.5, 3.0, -0.2], size: [0.2, 0.15]}
goals:
  - {object: b, pose: [3.5, 4.5, 1.0]}
  - {object: a, pose: [0.6, 4.6, 0.0]}
