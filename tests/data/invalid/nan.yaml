version: 1
name: not a number
control: {torque_nm: .nan}
steps:
  - straight: {distance_m: .inf}
