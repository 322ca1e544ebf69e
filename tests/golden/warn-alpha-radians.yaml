version: 1
name: alpha in radians
steps:
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 0.6, beta_deg: 15, omega_rad_s: 1.6}
      retry: {attempts: 3, backoff_m: 0.5}
