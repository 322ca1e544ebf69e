"""Mission text templates shared by several test modules (format with .format(...))."""

#: Course D with a sim backend, on_abort, detector threshold and retry budget to fill in.
COURSE_D = """\
version: 1
name: {name}
pipe: courses/D
backend:
  sim: {sim}
on_abort: {on_abort}
steps:
  - straight: {{distance_m: 0.25}}
  - tbranch:
      exit: branch
      trajectory: {{alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}}
      detector: {{moving_average: {{threshold_deg: {threshold}, min_samples: 10}}}}
      retry: {{attempts: {attempts}, backoff_m: 0.25}}
  - straight: {{distance_m: 0.3}}
"""
