version: 1
name: !!python/module:subprocess
steps: []
