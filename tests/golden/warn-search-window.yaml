version: 1
name: a search window that reaches the next bend
pipe: pipes/pass-straight.yaml
steps:
  - straight: {distance_m: 0.3}
  - tbranch:
      exit: main
      search_m: 0.8
      retry: {attempts: 3, backoff_m: 0.8}
      settle_m: 0.1
