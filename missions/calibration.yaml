# yaml-language-server: $schema=../schema/mission.schema.json
# A calibration mission (docs/calibration.md): record it three times on the robot,
# then `airo-mission calibrate RUN1 RUN2 RUN3 -o my-robot.yaml`.
# Course C's tee (horizontal branch -> vertical main, wall in front): the head
# loses contact at the edge 0.5 m on and swings in the vertical plane, so its
# weight acts on the spring (the known torque that separates K from the natural
# angle). Two contact-loss transients per run, each recorded under torque control.
version: 1
name: calibration
description: "straight run (noise), torque steps, two contact-loss transients under torque control at a vertical tee, a T-branch"
robot: airo-5.2
pipe: courses/C
backend:
  sim: {seed: 11}
control: {torque_nm: -1.0, speed_mps: 0.05}
safety: {max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.2}                   # 4 s at -1 Nm: potentiometer noise
  - straight: {distance_m: 0.1, torque_nm: -0.5}  # torque steps: joint compliance, pot offsets
  - straight: {distance_m: 0.1, torque_nm: -1.5}
  - straight: {distance_m: 0.14}                  # past the edge at ~0.5 m: transient 1, under torque control
  - inspect: {label: contact-loss transient, dwell_s: 2}
  - return: {distance_m: 0.3}                     # back before the edge: contact restored
  - straight: {distance_m: 0.3}                   # past the edge again: transient 2
  - inspect: {label: contact-loss transient, dwell_s: 2}
  - return: {distance_m: 0.3}
  - tbranch:
      exit: main
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      search_m: 0.5
      retry: {attempts: 5, backoff_m: 0.5}
  - straight: {distance_m: 0.3}
