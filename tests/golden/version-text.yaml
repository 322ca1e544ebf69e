version: "1"
name: a quoted version
steps:
  - straight: {distance_m: 0.25}
