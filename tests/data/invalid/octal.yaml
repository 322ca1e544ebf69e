version: 1
name: octal seed
backend:
  sim: {seed: 012}
steps:
  - straight: {distance_m: 0.25}
