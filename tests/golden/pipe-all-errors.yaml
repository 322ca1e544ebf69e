version: 1
name: a pipe file with a bad key and an impossible bore
pipe: pipes/bad-bore.yaml
steps:
  - straight: {distance_m: 0.25}
