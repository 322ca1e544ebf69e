version: 1
name: a pipe file with a bad key and the bore in millimetres
inner_diameter_m: 104
segments:
  - straight: {length_m: 1.0, colour: grey}
