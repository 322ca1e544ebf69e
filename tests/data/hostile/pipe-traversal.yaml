version: 1
name: traversal
pipe: ../../../../../../../../etc/passwd
steps:
  - straight: {distance_m: 0.1}
