version: 1
name: speed in centimetres per second
control: {speed_mps: 5}
steps:
  - straight: {distance_m: 0.25}
