version: 1
name: plugins
plugins: [antigravity, "os:system", ../../evil_plugin]
steps:
  - straight: {distance_m: 0.05}
