version: 1
name: replay-zero
backend:
  replay: {log_path: /dev/zero}
steps:
  - straight: {distance_m: 0.1}
