name: p
inner_diameter_m: .nan
segments: []
