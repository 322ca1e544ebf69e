version: 1
name: pass-straight
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 0.5}
  - tee: {entry: main, exit: main}
  - straight: {length_m: 0.3}
  - bend: {angle_deg: 90, radius_m: 0.15}
  - straight: {length_m: 0.5}
