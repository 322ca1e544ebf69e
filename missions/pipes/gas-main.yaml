# yaml-language-server: $schema=../../schema/pipe.schema.json
# A horizontal 4 in gas main with three equal tees: the first two are passed
# straight along the main line, the third is taken into its branch.
version: 1
name: gas-main
description: "main line past two tees, then into the branch of the third"
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 0.5, inclination_deg: 0}
  - tee: {entry: main, exit: main, entry_inclination_deg: 0, exit_inclination_deg: 0}
  - straight: {length_m: 0.6, inclination_deg: 0}
  - tee: {entry: main, exit: main, entry_inclination_deg: 0, exit_inclination_deg: 0}
  - straight: {length_m: 0.6, inclination_deg: 0}
  - tee: {entry: main, exit: branch, entry_inclination_deg: 0, exit_inclination_deg: 0}
  - straight: {length_m: 0.7, inclination_deg: 0}
