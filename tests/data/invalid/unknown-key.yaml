version: 1
nmae: unknown key
steps:
  - straight: {distance_m: 0.25, speed: 0.05}
