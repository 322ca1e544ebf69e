version: 1
name: omega in degrees per second
steps:
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 90}
