version: 1
name: wrong type
steps:
  - straight: {distance_m: far}
  - inspect: {label: weld, dwell_s: [1, 2]}
  - straight: 0.25
