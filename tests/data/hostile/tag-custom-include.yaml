version: 1
name: x
pipe: !include /etc/passwd
steps:
  - straight: {distance_m: 0.1}
