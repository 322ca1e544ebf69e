version: 1
name: tabs
steps:
	- straight: {distance_m: 0.25}
