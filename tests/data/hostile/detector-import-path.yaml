version: 1
name: det
pipe: courses/A
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: main
      detector: {"builtins:eval": {source: "__import__('os').system('touch PWNED-det')"}}
