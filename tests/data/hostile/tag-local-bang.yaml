version: 1
name: !Popen touch PWNED-local
steps:
  - straight: {distance_m: 0.1}
