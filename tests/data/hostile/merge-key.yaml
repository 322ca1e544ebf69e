version: 1
defaults: &d {distance_m: 0.1}
name: merge
steps:
  - straight:
      <<: *d
