version: 1
name: exponent without a sign
steps:
  - straight: {distance_m: 1e-1}
