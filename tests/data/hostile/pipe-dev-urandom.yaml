version: 1
name: urandom
pipe: /dev/urandom
steps:
  - straight: {distance_m: 0.1}
