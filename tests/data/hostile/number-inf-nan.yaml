version: 1
name: inf
steps:
  - straight: {distance_m: .inf}
  - straight: {distance_m: .nan}
