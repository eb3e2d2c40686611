name: apple-row-navigation
description: >
  Seed 004: a robot drives the centre line between rows of a modern apple orchard
  (rows 4 m apart, plants 1 m, trunk region 0.85 m) at 0.5 m/s with a horizontal
  Lakibeam1 at 0.489 m; dense side branches and weeds.
duration: 20.0
orchard:
  kind: modern_apple
  rows: 4
  first_row_y: -6.0
  row_spacing: [4.0, 4.0]       # seed 004 §3: rows 4 m apart
  plant_spacing: [0.95, 1.05]   # plants 1 m apart
  row_length: 30.0
  trunk_height: [0.80, 0.90]    # trunk region 0.85 m
  trunk_radius: [0.03, 0.05]
  crown_height: [2.0, 2.6]
  crown_radius: [0.4, 0.6]
  leaves_per_m3: 180            # summer canopy, leaf area density ≈ 1.1 m²/m³
  leaf_size: 0.12
  branches_per_tree: 8          # dense summer side branches (seed 004 Fig. 23)
  posts_every: 10
  post_height: 3.2
  wire_heights: [1.2, 2.0, 2.8]
  grass_height: [0.05, 0.35]    # weeds
  grass_per_m2: 15
  herbicide_strip: 1.0
terrain:
  undulation: 0.05
robot:
  mode: path
  start: [1.0, 0.0, 0.0]        # the centre line between the rows at y = -2 and 2
  path: [[32.0, 0.0]]
  speed: 0.5
  size: [0.9, 0.6, 0.4]
lidar:
  profile: lakibeam1
  xyz: [0.3, 0.0, 0.489]        # seed 004 §3: lidar 0.489 m above the ground
