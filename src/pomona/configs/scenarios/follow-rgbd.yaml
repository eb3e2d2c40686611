name: follow-rgbd
description: >
  Seed 001 §2.2, §3.2.3 with the camera: follow-yard (flat yard, bare trunks, the robot in closed loop, the worker
  2.2 m ahead on a gentle curve, one distractor passing the worker, one crate pushed across) seen by a RealSense-like
  RGB-D camera at the robot's front. The worker (red shirt, dark jeans) and the distractor (white shirt, khaki
  trousers) are dressed clearly differently, so appearance tells them apart.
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
  # Worker (target, id 0): the follow-yard path (1 s wait, then 1.0 m/s on a gentle left curve).
  - id: 0
    path: [[2.2, 0.0], [5.0, 0.2], [8.0, 0.8], [11.0, 1.4], [14.0, 1.5], [17.0, 1.0], [20.0, 0.2]]
    speed: 1.0
    pauses: {0: 1.0}
    shirt: [0.70, 0.13, 0.12]   # red
    trousers: [0.12, 0.15, 0.25] # dark denim
  # Distractor: towards the robot at y = -0.6, 1.2 m/s, passes the worker at t ≈ 4.5 s and the robot at ≈ 5.6 s.
  - id: 1
    path: [[12.0, -0.6], [-4.0, -0.6]]
    speed: 1.2
    shirt: [0.86, 0.86, 0.84]   # white
    trousers: [0.58, 0.52, 0.38] # khaki
movers:
  # The follow-yard crate stack (1.24 m) pushed across right behind the worker at x = 8.5 from 4.8 s.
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
