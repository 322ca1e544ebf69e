version: 1
name: x
steps:
  - straight: {distance_m: 1e999}
