version: 1
name: x
steps:
  - straight: {distance_m: !!python/name:os.system }
