version: 1
name: importer
steps:
  - subprocess.Popen: {args: [touch, PWNED-dotted]}
