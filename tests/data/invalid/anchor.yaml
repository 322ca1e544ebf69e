version: 1
name: anchors
steps:
  - straight: &s {distance_m: 0.25}
  - straight: *s
