# Course A of the paper's Table III (Fig. 11); geometry chosen in docs/courses.md.
version: 1
name: course-A
description: "horizontal T, from the branch into the main line (wall in front)"
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 0.5, inclination_deg: 0}
  - tee: {entry: branch, exit: main, entry_inclination_deg: 0, exit_inclination_deg: 0}
  - straight: {length_m: 1.0, inclination_deg: 0}
