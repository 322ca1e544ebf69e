version: 1
name: m
steps:
  - straight: {distance_m: 0.1}
