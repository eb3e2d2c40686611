name: rows-room
description: >
  Seed 004 §3.1.1 indoor calibration run: the rolling 2D lidar (Lakibeam1 on the
  servo, rolled about x) makes a full revolution at 27.5°/s (13.1 s) on a static
  0.97 × 0.78 × 0.36 m robot in an 8 × 6 m room (walls 2.6 m, flat floor, no ceiling)
  with cabinets, a display screen, tables and boxes for planar structure; the two
  half revolutions (0–180°, 180–360°) see the same room, so the assembly error
  (rolling.extrinsic_*) shows as a misalignment between them.
duration: 14.0
room:
  x_min: 0.0
  y_min: 0.0
  x_max: 8.0
  y_max: 6.0
  height: 2.6
clutter:
  - {kind: electric_cabinet, x: 0.32, y: 1.2}                    # against the west wall
  - {kind: electric_cabinet, x: 0.32, y: 2.0}
  - {kind: display_screen, x: 5.5, y: 5.85, yaw_deg: 90.0}       # on the north wall, 0.7–1.8 m
  - {kind: table, x: 2.0, y: 4.8, size: [1.4, 0.8, 0.75]}
  - {kind: table, x: 6.6, y: 1.6, yaw_deg: 90.0}
  - {kind: small_cabinet, x: 7.8, y: 3.4}
  - {kind: box, x: 1.6, y: 0.6, size: [0.8, 0.6, 0.9]}
  - {kind: box, x: 5.6, y: 4.2, yaw_deg: 30.0, size: [0.6, 0.6, 1.2]}
robot:
  mode: static
  start: [3.6, 2.8, 0.0]
  size: [0.97, 0.78, 0.36]      # seed 004 §2.1
  track_width: 0.66
lidar:
  profile: lakibeam1
  xyz: [0.3, 0.0, 0.489]        # seed 004 §2.2.1: d = 489 mm
  chunks: 20                    # 27.5°/s: 0.69° per scan, 0.034° per chunk
rolling:
  mode: revolve
  omega_deg_s: 27.5             # seed 004 §3.1.1
