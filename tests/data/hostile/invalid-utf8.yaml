version: 1
name: Ã(
steps: []
