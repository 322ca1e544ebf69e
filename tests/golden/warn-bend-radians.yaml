version: 1
name: bend angle in radians
steps:
  - straight: {distance_m: 0.3}
  - bend: {angle_deg: 1.5708}
