version: true
name: a boolean version
steps:
  - straight: {distance_m: 0.25}
