version: 1
name: shadow
pipe: /etc/shadow
steps:
  - straight: {distance_m: 0.1}
