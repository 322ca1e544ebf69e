# yaml-language-server: $schema=../schema/mission.schema.json
# Course B of the paper's Table III: the robot starts 0.25 m before the junction
# and runs the automatic T-branch algorithm with the paper's settings (section IV-C).
version: 1
name: course-B
description: "horizontal T, from the main line into the branch (no wall in front)"
robot: airo-5.2
pipe: courses/B
backend:
  sim: {seed: 2}
control: {torque_nm: -1.0, speed_mps: 0.05}
safety: {max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      retry: {attempts: 5, backoff_m: 0.25}
  - straight: {distance_m: 0.3}
