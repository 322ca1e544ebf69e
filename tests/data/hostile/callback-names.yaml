version: 1
name: cb
on_abort: __import__('os').system
on_enter: os.system
steps:
  - straight: {distance_m: 0.1, callback: "os:system"}
