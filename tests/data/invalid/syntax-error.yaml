version: 1
name: syntax error
steps: [ {straight: {distance_m: 0.25}
  - inspect: {label: a}
