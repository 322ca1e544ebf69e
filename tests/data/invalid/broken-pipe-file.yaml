version: 1
name: refers to a broken pipe file
pipe: pipes/broken.yaml
steps:
  - straight: {distance_m: 0.25}
