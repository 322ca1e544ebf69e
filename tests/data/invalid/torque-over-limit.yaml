version: 1
name: broken
pipe: courses/B
backend:
  sim: {seed: 1}
control: {torque_nm: -4.0}
safety: {max_joint_torque_nm: 5.0}
steps:
  - straight: {distance_m: 0.25, torque_nm: 6}
