version: 1
name: broken
pipe: courses/B
backend:
  sim: {seed: 1}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: no
