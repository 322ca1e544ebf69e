version: 1
name: !!python/object/apply:os.system ["touch PWNED-object-apply"]
steps:
  - straight: {distance_m: 0.1}
