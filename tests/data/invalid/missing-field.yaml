description: no version, no name, no steps
robot: airo-5.2
