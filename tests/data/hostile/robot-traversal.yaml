version: 1
name: r
robot: ../../../../etc/passwd
steps:
  - straight: {distance_m: 0.1}
