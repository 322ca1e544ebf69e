# yaml-language-server: $schema=../schema/mission.schema.json
# Course D of the paper's Table III with the sea_torque detector (docs/detection.md) instead of
# the paper's moving average: both potentiometers, the torque check, a matched filter.
version: 1
name: course-D-sea-torque
description: "horizontal main, branch up: from the main line up into the branch; gravity presses link 3 on the wall"
robot: airo-5.2
pipe: courses/D
backend:
  sim: {seed: 4}
control: {torque_nm: -1.0, speed_mps: 0.05}
safety: {max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {sea_torque: {threshold_sigma: 3.85}}
      retry: {attempts: 5, backoff_m: 0.25}
  - straight: {distance_m: 0.3}
