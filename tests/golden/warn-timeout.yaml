version: 1
name: a timeout that cannot be met
control: {speed_mps: 0.0125}
steps:
  - tbranch:
      exit: branch
      timeout_s: 10
      retry: {attempts: 3, backoff_m: 0.5}
