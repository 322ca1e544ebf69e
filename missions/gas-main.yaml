# yaml-language-server: $schema=../schema/mission.schema.json
# The most common route in a gas main: pass tees straight along the main line,
# then turn into the branch of a later one. A tbranch step with exit: main on a
# tee entered from the main line drives through it by the pipe map (no bend, no
# contact loss to detect); the third tee is the paper's T-branch travel.
version: 1
name: gas-main
description: "pass two tees straight along the main, turn into the branch of the third"
pipe: pipes/gas-main.yaml
backend:
  sim: {seed: 3}
control: {torque_nm: -1.0, speed_mps: 0.05}
steps:
  - straight: {distance_m: 0.3}
  - tbranch: {exit: main}
  - straight: {distance_m: 0.3}
  - tbranch: {exit: main}
  - straight: {distance_m: 0.3}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      search_m: 0.5
      retry: {attempts: 5, backoff_m: 0.5}
  - straight: {distance_m: 0.3}
