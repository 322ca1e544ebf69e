version: 1
name: x
pipe: /dev/zero
steps:
  - straight: {distance_m: 0.1}
