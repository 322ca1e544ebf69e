version: 1
name: duplicate key
steps:
  - straight: {distance_m: 0.25}
name: second name
