version: 1
name: r
robot_overrides: {__class__: 1, __init__: 2}
steps:
  - straight: {distance_m: 0.1}
