version: 1
name: bellhere
steps:
  - straight: {distance_m: 0.25}
