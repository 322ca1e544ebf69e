version: 1
name: bad pipe reference
pipe: courses/K
steps:
  - straight: {distance_m: 0.25}
