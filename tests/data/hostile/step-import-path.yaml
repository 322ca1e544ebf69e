version: 1
name: importer
steps:
  - os:system: {command: touch PWNED-step}
