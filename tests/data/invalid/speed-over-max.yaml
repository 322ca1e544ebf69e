version: 1
name: broken
pipe: courses/B
backend:
  sim: {seed: 1}
control: {speed_mps: 0.1}
steps:
  - straight: {distance_m: 0.25, speed_mps: 0.09}
