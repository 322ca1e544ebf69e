version: 1
name: ../../../../../../tmp/airo-hostile-escape
steps:
  - straight: {distance_m: 0.05}
