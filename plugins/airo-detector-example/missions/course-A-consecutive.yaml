# Course A of the paper's Table III with the plugin's detector instead of eq. (18).
# Needs the plugin installed: pip install -e plugins/airo-detector-example
version: 1
name: course-A-consecutive
description: "horizontal T, branch to main, wall in front; detector from the airo-detector-example plugin"
robot: airo-5.2
plugins: [airo-detector-example]   # the distribution that provides the 'consecutive' detector
pipe: courses/A
backend:
  sim: {seed: 1}
control: {torque_nm: -1.0, speed_mps: 0.05}
safety: {max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: main
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {consecutive: {threshold_deg: 0.8, consecutive_samples: 2}}
      retry: {attempts: 5, backoff_m: 0.25}
  - straight: {distance_m: 0.3}
