version: 1
name: café
steps:
  - straight: {distance_m: 0.25}
