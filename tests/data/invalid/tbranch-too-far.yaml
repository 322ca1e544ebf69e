version: 1
name: broken
pipe: courses/B
backend:
  sim: {seed: 1}
steps:
  - tbranch: {exit: branch, search_m: 0.3}
