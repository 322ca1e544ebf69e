version: 1
name: zero
pipe: /dev/zero
steps:
  - straight: {distance_m: 0.1}
