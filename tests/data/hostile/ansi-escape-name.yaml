version: 1
name: "\e[2J\e[31mowned\e[0m"
steps:
  - straight: {distance_m: 0.1}
