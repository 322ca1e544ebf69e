# yaml-language-server: $schema=../../schema/pipe.schema.json
# A horizontal 4 in route: a straight, a 90° bend, a straight and a tee taken
# into its branch (like course B), then the branch line.
version: 1
name: inspection-route
description: "straight, 90° bend, straight, horizontal tee into the branch, branch line"
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 0.4, inclination_deg: 0}
  - bend: {angle_deg: 90, radius_m: 0.15, plane_deg: 0}
  - straight: {length_m: 0.4, inclination_deg: 0}
  - tee: {entry: main, exit: branch, entry_inclination_deg: 0, exit_inclination_deg: 0}
  - straight: {length_m: 0.7, inclination_deg: 0}
