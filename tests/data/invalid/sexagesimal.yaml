version: 1
name: base 60
steps:
  - inspect: {label: weld, dwell_s: 1:30}
