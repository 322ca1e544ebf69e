version: 1
name: unit in a number
steps:
  - straight: {distance_m: 25cm}
