version: 1
name: unknown robot
robot: airo-5.1
robot_overrides: {max_sped_mps: 0.1}
steps:
  - straight: {distance_m: 0.25}
