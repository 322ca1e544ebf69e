version: 1
name: steps is not a list
steps: straight
