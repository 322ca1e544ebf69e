version: 1
name: bell
