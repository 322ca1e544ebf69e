version: 1
name: broken
pipe: courses/B
backend:
  sim: {seed: 1}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      detector:
        moving_average: {threshold_deg: 1.0, min_samples: 0, window: 5}
      retry: {attempts: 2, adapt: {threshold_deg: [1.0, 0.9, 0.8]}}
