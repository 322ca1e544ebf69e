version: 1
name: explicit int tag on a base-60 number
steps:
  - inspect: {label: valve, dwell_s: !!int 1:20}
