# yaml-language-server: $schema=../schema/mission.schema.json
# Straight runs and bends under torque control only (no T-branch): the robot
# keeps τ3d = -1.0 Nm and rolls to each bend's plane before it.
version: 1
name: survey
description: "survey of a 4 in run with two bends; inspect after each bend"
robot: airo-5.2
pipe: pipes/survey.yaml
backend:
  sim: {seed: 11}
control: {torque_nm: -1.0, speed_mps: 0.05}
safety: {max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.55}
  - bend: {angle_deg: 90, plane_deg: 0}
  - inspect: {label: "after bend 1", dwell_s: 2}
  - straight: {distance_m: 0.45}
  - bend: {angle_deg: 45, plane_deg: 90, roll_tolerance_deg: 10}
  - straight: {distance_m: 0.4}
  - inspect: {label: "end of survey", dwell_s: 2}
