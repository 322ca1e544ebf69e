# yaml-language-server: $schema=../schema/mission.schema.json
# A longer route: straight runs, a bend, a T-branch into the branch line,
# inspection stops, and a return to the entry.
version: 1
name: inspection-route
description: "inspect a weld, pass a bend and a tee into the branch, inspect it, return to the entry"
robot: airo-5.2
pipe: pipes/inspection-route.yaml
backend:
  sim: {seed: 21}
control: {torque_nm: -1.0, speed_mps: 0.05}
safety: {max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}
on_abort: return
steps:
  - straight: {distance_m: 0.25}
  - inspect: {label: "weld 1", dwell_s: 2}
  - straight: {distance_m: 0.15}
  - bend: {angle_deg: 90, plane_deg: 0}
  - straight: {distance_m: 0.15}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      search_m: 0.5
      retry: {attempts: 5, backoff_m: 0.25, adapt: {threshold_deg: [1.0, 0.9, 0.8]}}
  - straight: {distance_m: 0.3}
  - inspect: {label: "branch line", dwell_s: 2}
  - return: {to: entry}
