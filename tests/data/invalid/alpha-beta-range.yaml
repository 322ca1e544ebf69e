version: 1
name: broken
pipe: courses/B
backend:
  sim: {seed: 1}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 80, beta_deg: 20, omega_rad_s: 1.0}
