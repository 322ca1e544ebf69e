version: 1
name: &a m
steps: [*a, *a]
