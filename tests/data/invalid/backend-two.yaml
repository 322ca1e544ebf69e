version: 1
name: two backends
backend: {sim: {seed: 1}, can: {interface: virtual}}
steps:
  - straight: {distance_m: 0.25}
