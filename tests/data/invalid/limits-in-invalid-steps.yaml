version: 1
name: broken
pipe: courses/B
backend:
  sim: {seed: 1}
steps:
  - straight: {distance_m: 0.25, speed_mps: 0.09, spead_mps: 0.05}
  - tbranch:
      exit: sideways
      trajectory: {alpha_deg: 80, beta_deg: 20, omega_rad_s: 1.0}
      torque_nm: -5.0
  - straight: {distance_m: -1, speed_mps: -0.2}
