version: 1
name: decimal comma
steps:
  - straight:
      distance_m: 0,3
