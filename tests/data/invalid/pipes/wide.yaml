version: 1
name: 8 inch main
inner_diameter_m: 0.2
segments:
  - straight: {length_m: 2.0}
