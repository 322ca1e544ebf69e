version: 1
name: replay-passwd
backend:
  replay: {log_path: ../../../../../../etc/passwd}
steps:
  - straight: {distance_m: 0.1}
