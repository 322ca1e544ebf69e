version: 1
name: environ
pipe: /proc/self/environ
steps:
  - straight: {distance_m: 0.1}
