version: 1
name: bad-bore
inner_diameter_m: 0.5
segments:
  - straight: {length_m: 1.0, colour: grey}
  - bend: {angle_deg: 90, radius_m: 0.1}
  - straight: {length_m: 0.5}
