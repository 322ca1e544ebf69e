version: 1
name: explicit bool tag on a YAML 1.1 word
on_abort: stop
steps:
  - straight: {distance_m: 0.25, speed_mps: !!bool yes}
