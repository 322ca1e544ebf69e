version: 1
name: bad override value
robot_overrides: {max_speed_mps: -0.1, sea_stiffness_nm_per_deg: stiff}
steps:
  - straight: {distance_m: 0.25}
