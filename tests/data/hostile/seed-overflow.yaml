version: 1
name: seed
backend:
  sim: {seed: 1000000000000000000000000000000000000000}
steps:
  - straight: {distance_m: 0.1}
