version: 2
name: a version that does not exist
steps:
  - straight: {distance_m: 0.25}
