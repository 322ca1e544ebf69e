version: 1
name: return with two targets
steps:
  - straight: {distance_m: 0.25}
  - return: {to: entry, distance_m: 0.25}
