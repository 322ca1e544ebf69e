version: 1
name: be
backend:
  os.path:join: {a: b}
steps:
  - straight: {distance_m: 0.1}
