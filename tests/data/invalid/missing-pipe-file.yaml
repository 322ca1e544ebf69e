version: 1
name: missing pipe file
pipe: pipes/not-there.yaml
steps:
  - straight: {distance_m: 0.25}
