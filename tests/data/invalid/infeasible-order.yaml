version: 1
name: broken
pipe: courses/B
backend:
  sim: {seed: 1}
steps:
  - straight: {distance_m: 0.25}
  - bend: {angle_deg: 90}
  - tbranch: {exit: branch}
