# yaml-language-server: $schema=../schema/mission.schema.json
# A long main as a newcomer writes it from gas-main.yaml: straights up to each
# tee, the two service tees passed straight, the bend, and the turn into the
# branch of the tee at about 40 m with the example's search_m and five attempts.
# After 40 m the odometry is tens of centimetres out (2 cm + 2 % tolerance,
# 0.82 m at 40 m): the engine searches the window that covers it (docs/detection.md).
version: 1
name: long-main
description: "44 m of 4 in main: pass two tees, the 45° bend, turn into the branch at 40 m"
pipe: pipes/long-main.yaml
backend:
  sim: {seed: 5}
control: {torque_nm: -1.0, speed_mps: 0.05}
steps:
  - straight: {distance_m: 11.8}
  - tbranch: {exit: main}
  - straight: {distance_m: 11.8}
  - tbranch: {exit: main}
  - straight: {distance_m: 7.9}
  - bend: {angle_deg: 45, plane_deg: 0}
  - straight: {distance_m: 7.3}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      search_m: 0.5
      retry: {attempts: 5, backoff_m: 0.5}
  - straight: {distance_m: 0.3}
