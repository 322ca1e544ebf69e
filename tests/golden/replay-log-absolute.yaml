version: 1
name: replay log outside the mission folder
backend:
  replay: {log_path: /var/log/frames.blf}
steps:
  - straight: {distance_m: 0.25}
