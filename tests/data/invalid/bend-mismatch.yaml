version: 1
name: bend angle and plane do not match
pipe: pipes/survey.yaml
steps:
  - straight: {distance_m: 0.6}
  - bend: {angle_deg: 45, plane_deg: 90}
