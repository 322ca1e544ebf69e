version: 1
name: a
name: b
steps:
  - straight: {distance_m: 0.1}
