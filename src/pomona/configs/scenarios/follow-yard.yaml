name: follow-yard
description: >
  Seed 001 §3.2.3, cheap closed-loop following for fault-injection campaigns of
  many short (8–15 s) runs: flat yard with a few bare trunks, the transport robot
  (robot.mode external) with an RPLIDAR S2 at 1.1 m (seed 000 §4.1) at the origin,
  the worker 2.2 m ahead walking a gentle curve at 1.0 m/s (seed 001 §3.2.4:
  0.6–1.5 m/s), one distractor passing the worker and one crate stack pushed across
  in front of the robot. Both events happen within the first 8 s (times assume the
  robot ~2 m behind the worker).
duration: 12.0
orchard:
  kind: citrus
  rows: 2                       # two rows of bare trunks at y = -3 and 3: landmarks and clutter, no canopy
  first_row_y: -3.0
  row_spacing: [6.0, 6.0]
  plant_spacing: [3.0, 3.6]
  start_x: -2.0
  row_length: 22.0
  trunk_height: [1.3, 1.5]      # tall enough to cross the lidar plane at 1.1 m
  trunk_radius: [0.06, 0.10]
  crown_height: [0.4, 0.6]
  crown_radius: [0.3, 0.4]
  leaves_per_m3: 0              # no leaf meshes: ≥ 200 scans/s on one core
  branches_per_tree: 0
terrain:
  margin: 4.0                   # flat (a plane)
walkers:
  # Worker (target, id 0): 2.2 m ahead of the robot, a gentle left curve and back, 1.0 m/s. At (8, 0.8) at 5.9 s,
  # (11, 1.4) at 8.9 s, (14, 1.5) at 11.9 s; the path lasts 18.1 s, longer than any campaign run.
  - id: 0
    path: [[2.2, 0.0], [5.0, 0.2], [8.0, 0.8], [11.0, 1.4], [14.0, 1.5], [17.0, 1.0], [20.0, 0.2]]
    speed: 1.0
    pauses: {0: 1.0}              # ready beside the robot for 1 s (the robot locks on), then off
  # Distractor: walks towards the robot at y = -0.6, 1.2 m/s: passes the worker at t ≈ 4.5 s (x ≈ 6.7, 1.1 m
  # apart) and the robot at t ≈ 5.6 s (~0.3 m from its side). Set body_like: 0 for a look-alike (target swap).
  - id: 1
    path: [[12.0, -0.6], [-4.0, -0.6]]
    speed: 1.2
movers:
  # Intrusion (seed 001 §3.2.4: obstacles appear in front of the robot): a crate stack (1.24 m, above the lidar
  # plane) pushed across the robot's way at x = 8.5 right behind the worker, 0.8 m/s: starts at 4.8 s, enters
  # the robot's corridor ~0.85 m ahead of its bumper at ~6.6 s, blocks (8.5, 0.8) 7.3–8.3 s, clears at ~9.2 s.
  - kind: fruit_crate
    path: [[8.5, -1.2], [8.5, 0.8], [8.5, 2.8]]
    speed: 0.8
    start_time: 4.8
    pauses: {1: 1.0}
robot:
  mode: external                # closed loop: (v, ω) from the following controller under test
  start: [0.0, 0.0, 0.0]
  size: [1.2, 0.9, 0.5]         # seed 000 Table 1: 1200 × 900 mm (as citrus-following)
  track_width: 0.9
  max_speed: 1.8
  command_latency: 0.05
  max_decel: 2.5               # brakes harder than it accelerates: 1.5 m/s stops in 0.45 m (seed 001 §2.3.2)
lidar:
  profile: rplidar_s2
  xyz: [0.0, 0.0, 1.1]          # seed 000 §4.1: 1.1 m above the ground
