version: 1
name: speed with a unit
control: {speed_mps: 5 cm/s}
steps:
  - straight: {distance_m: 0.25}
