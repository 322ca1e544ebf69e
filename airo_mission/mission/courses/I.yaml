# Course I of the paper's Table III (Fig. 11); geometry chosen in docs/courses.md.
version: 1
name: course-I
description: "vertical main, horizontal branch: from the branch into the main line going down"
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 0.5, inclination_deg: 0}
  - tee: {entry: branch, exit: main, entry_inclination_deg: 0, exit_inclination_deg: -90}
  - straight: {length_m: 1.0, inclination_deg: -90}
