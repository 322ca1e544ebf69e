version: 1
name: back-off shorter than the search
steps:
  - tbranch:
      exit: branch
      search_m: 0.5
      retry: {attempts: 5, backoff_m: 0.2}
