version: 1
name: merge key
steps:
  - straight:
      <<: {distance_m: 0.25}
