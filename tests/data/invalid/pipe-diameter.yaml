version: 1
name: pipe too wide for the robot
pipe: pipes/wide.yaml
steps:
  - straight: {distance_m: 0.25}
