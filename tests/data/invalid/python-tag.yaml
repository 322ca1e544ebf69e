version: 1
name: !!python/object/apply:os.system ["echo owned"]
steps:
  - straight: {distance_m: 0.25}
