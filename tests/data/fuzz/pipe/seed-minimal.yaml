name: p
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 1.0}
