version: 1.0
name: a float version
steps:
  - straight: {distance_m: 0.25}
