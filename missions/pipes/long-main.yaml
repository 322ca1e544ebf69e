# yaml-language-server: $schema=../../schema/pipe.schema.json
# A 4 in gas main of 44 m as a crew meets it: two service tees passed straight
# along the main, a 45° bend, and the branch of a third tee at about 40 m.
version: 1
name: long-main
description: "44 m of 4 in main: two service tees, a 45° bend, the branch of the tee at 40 m"
inner_diameter_m: 0.104
material: cast iron
nominal_size: 4 in
chainage_datum: {reference: "valve V7 (launch pit)", offset_m: 0.0}
segments:
  - straight: {length_m: 12.0, inclination_deg: 0}
  - tee: {id: T1, name: "service to No. 12", entry: main, exit: main, entry_inclination_deg: 0, exit_inclination_deg: 0}
  - straight: {length_m: 12.0, inclination_deg: 0}
  - tee: {id: T2, name: "service to No. 24", entry: main, exit: main, entry_inclination_deg: 0, exit_inclination_deg: 0}
  - straight: {length_m: 8.0, inclination_deg: 0}
  - bend: {angle_deg: 45, radius_m: 0.3, plane_deg: 0}
  - straight: {length_m: 7.5, inclination_deg: 0}
  - tee: {id: T3, name: "branch to No. 40", entry: main, exit: branch, entry_inclination_deg: 0, exit_inclination_deg: 0}
  - straight: {length_m: 1.0, inclination_deg: 0}
