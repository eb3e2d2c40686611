name: rows-uturn
description: >
  Seed 004 §3.1.2: the rolling 2D lidar (Lakibeam1 rolled about x, sweep ±30° at
  7.5°/s) on a 0.97 × 0.78 × 0.36 m robot that drives the centre line (y = 0) of a
  modern apple orchard (rows 4 m apart at y = -6, -2, 2, 6; plants 1 m; 30 m rows)
  at 0.5 m/s from x = 18 m to the row end, makes a U-turn (radius 2 m, about (31, 2))
  into the next alley (y = 4) and drives back to x = 24 m (stopping there after about 51 s).
duration: 53.0
orchard:
  kind: modern_apple
  rows: 4                       # rows at y = -6, -2, 2, 6
  first_row_y: -6.0
  row_spacing: [4.0, 4.0]       # seed 004 §2.2.1: rows 4 m apart
  plant_spacing: [0.95, 1.05]   # plants 1 m apart
  row_length: 30.0
  trunk_height: [0.80, 0.90]    # trunk region h ≈ 0.85 m
  trunk_radius: [0.03, 0.05]
  crown_height: [2.0, 2.6]
  crown_radius: [0.4, 0.6]
  leaves_per_m3: 180            # summer canopy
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
  start: [18.0, 0.0, 0.0]       # centre line between the rows at y = -2 and y = 2
  # to the row end (x = 30), a U-turn of radius 2 m about (31, 2) round the end of the row at y = 2,
  # into the next alley (centre line y = 4) and back 6 m (seed 004 §3.1.2: U-turn at the row end)
  path: [[30.0, 0.0], [31.0, 0.0], [32.41, 0.59], [33.0, 2.0], [32.41, 3.41], [31.0, 4.0], [30.0, 4.0], [24.0, 4.0]]
  speed: 0.5                    # seed 004: 0.5 m/s (also run at 0.2: --set robot.speed=0.2)
  size: [0.97, 0.78, 0.36]      # seed 004 §2.1: 974 × 782 × 364 mm
  track_width: 0.66
lidar:
  profile: lakibeam1
  xyz: [0.3, 0.0, 0.489]        # seed 004 §2.2.1: d = 489 mm
  chunks: 10
rolling:
  mode: sweep
  phi_deg: 60.0                 # seed 004 §2.2: φ = 60°
  omega_deg_s: 7.5              # ω = 7.5°/s: 0.25° per 30 Hz scan, T = 8 s
