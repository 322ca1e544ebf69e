version: 1
name: explicit int tag on an octal number
steps:
  - inspect: {label: valve, dwell_s: !!int 012}
