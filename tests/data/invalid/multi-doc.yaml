version: 1
name: first
steps:
  - straight: {distance_m: 0.25}
---
version: 1
name: second
