version: 1
name: decimal comma in braces
steps:
  - straight: {distance_m: 0,3}
