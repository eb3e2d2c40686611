name: follow-fusion
description: >
  Issue 9 fusion case: the follow-rgbd-similar yard, worker, crossings and crate stack, but the two distractors are
  the worker's lidar twins (body_like 0: the same torso size and reflectance, so a 2D lidar cannot tell them from the
  worker) in different clothes (blue and green shirts), and they cross close in front of the worker. The lidar alone
  may swap to a twin at a crossing; the camera alone loses the worker behind the crate; lidar tracking with camera
  re-identification should do better than either on WT.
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
  # Worker (target, id 0): the follow-yard path; at (5, 0.2) at 3.8 s, (8, 0.8) at 5.9 s, (11, 1.4) at 8.9 s.
  - id: 0
    path: [[2.2, 0.0], [5.0, 0.2], [8.0, 0.8], [11.0, 1.4], [14.0, 1.5], [17.0, 1.0], [20.0, 0.2]]
    speed: 1.0
    pauses: {0: 1.0}
    shirt: [0.70, 0.13, 0.12]
    trousers: [0.12, 0.15, 0.25]
  # Look-alike 1: crosses right to left at x = 4.0 (between the robot's bumper, ~x 3.2, and the worker, ~x 5.3)
  # at 1.2 m/s, on the robot's line (y ≈ 0) at t ≈ 4.1 s; appears at 1.2 s, leaves at the far side.
  - id: 1
    path: [[4.0, -3.5], [4.0, 4.5]]
    speed: 1.2
    start_time: 1.2
    appear: false
    leave: true
    body_like: 0
    shirt: [0.15, 0.30, 0.70]   # blue
    trousers: [0.35, 0.33, 0.30]
  # Look-alike 2: crosses left to right at x = 10.0 (worker at ~11, robot bumper at ~9) on the worker's line
  # (y ≈ 1.2) at t ≈ 8.9 s.
  - id: 2
    path: [[10.0, 4.0], [10.0, -3.5]]
    speed: 1.2
    start_time: 6.6
    appear: false
    leave: true
    body_like: 0
    shirt: [0.20, 0.55, 0.20]   # green
    trousers: [0.55, 0.50, 0.40]
movers:
  # A 1.9 m stack of crates on a trolley pushed across right behind the worker at x = 8.5 from 4.8 s (as the
  # follow-yard crate, taller): it stands between robot and worker ~6.6–8.3 s and hides the worker (a short
  # disappearance); the robot must also stop for it (seed 001 §2.2.2, obstacle < 1 m).
  - kind: fruit_crate
    size: [0.5, 0.8, 1.9]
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
cameras:
  # RealSense-like RGB-D camera at the robot's front (seed 001 §2.1: a RealSense on the platform): 640×480 at 15 Hz,
  # 58° vertical field of view (the D435's depth FoV; with its colour sensor's 42° the head of a worker at the
  # 1.8 m follow distance leaves the frame), depth aligned to colour, RealSense depth errors (seed 001 Fig. 5–6).
  - name: camera
    width: 640
    height: 480
    fovy_deg: 58.0
    rate_hz: 15.0
    xyz: [0.62, 0.0, 1.0]
    rpy_deg: [0.0, 3.0, 0.0]       # pitched 3° down: head (1.8 m) and feet both in view from ≈ 1.8 m (keypoint check)
    depth_max: 10.0
    noise: {}                   # pomona.sim.depth_noise defaults: σ = 0.0042·z², 1 mm, edge band, holes in bright light
lighting: medium                # seed 001 Table 3: orchard main road, medium illumination
