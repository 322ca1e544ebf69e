version: 1
name: unknown backend
backend:
  simm: {seed: 1}
steps:
  - straight: {distance_m: 0.25}
