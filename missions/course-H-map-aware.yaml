# yaml-language-server: $schema=../schema/mission.schema.json
# Course H of the paper's Table III: the robot starts 0.25 m before the junction
# and runs the automatic T-branch algorithm with the paper's settings (section IV-C).
version: 1
name: course-H-map-aware
description: "vertical main, horizontal branch: up the main line into the branch"
robot: airo-5.2
pipe: courses/H
backend:
  sim: {seed: 8}
control: {torque_nm: -1.0, speed_mps: 0.05}
safety: {max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.2}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      retry: {attempts: 5, backoff_m: 0.25}
      arm_window_m: 0.1
      approach_speed_mps: 0.025
      false_trigger_budget: 0.01
  - straight: {distance_m: 0.3}
