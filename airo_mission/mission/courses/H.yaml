# Course H of the paper's Table III (Fig. 11); geometry chosen in docs/courses.md.
version: 1
name: course-H
description: "vertical main, horizontal branch: up the main line into the branch"
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 0.5, inclination_deg: 90}
  - tee: {entry: main, exit: branch, entry_inclination_deg: 90, exit_inclination_deg: 0}
  - straight: {length_m: 1.0, inclination_deg: 0}
