version: 1
name: be
backend:
  __class__: {}
steps:
  - straight: {distance_m: 0.1}
