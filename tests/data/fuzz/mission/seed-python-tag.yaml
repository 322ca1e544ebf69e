version: 1
name: !!python/object/apply:os.system ['true']
steps: []
