# yaml-language-server: $schema=../../schema/pipe.schema.json
# A 4 in run with two bends, for the straight-and-bend survey (missions/survey.yaml).
version: 1
name: survey
description: "horizontal run, a 90° bend in the robot's joint plane, then a 45° bend rolled by 90°"
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 0.6, inclination_deg: 0}
  - bend: {angle_deg: 90, radius_m: 0.15, plane_deg: 0}
  - straight: {length_m: 0.5, inclination_deg: 0}
  - bend: {angle_deg: 45, radius_m: 0.2, plane_deg: 90}
  - straight: {length_m: 0.5, inclination_deg: 0}
