version: 1
name: dir
pipe: /etc
steps:
  - straight: {distance_m: 0.1}
