version: 1
name: explicit float tag on a base-60 number
steps:
  - tbranch:
      exit: branch
      trajectory: {omega_rad_s: !!float 0:1.6}
