version: 1
name: broken
backend:
  sim: {seed: 1}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      detector: {cusum: {}}
      arm_window_m: 0.1
      approach_speed_mps: 0.2
      false_trigger_budget: 0.01
  - tbranch:
      exit: branch
      approach_speed_mps: 0.02
  - tbranch:
      exit: branch
      false_trigger_budget: 0.01
      retry: {attempts: 2, adapt: {threshold_deg: [1.0, 0.9]}}
