version: 1
name: broken pipe
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 0.5}
  - tee: {entry: branch, exit: branch}
  - elbow: {angle_deg: 90}
