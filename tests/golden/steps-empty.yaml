version: 1
name: no steps
steps: []
