name: orchard-follow
description: >
  Seed 001 §3.2.3–3.2.4, closed loop: a transport robot (robot.mode external: a
  following controller drives it from the scans) with an RPLIDAR S2 at 1.1 m
  (seed 000 §4.1) follows a fruit picker down a citrus lane (seed 000 §2.1) with
  picking stops and side steps into the canopy, round the row end into the next
  lane. Distractors: a picker in the neighbouring lane, a look-alike walking
  towards the robot past the worker, a person crossing between robot and worker
  through a cross alley, a person stepping out of the canopy in front of the
  robot, and a crate stack pushed across the lane in front of the robot.
  Event times assume the worker at 1.0 m/s and the robot 1.5–2.5 m behind her;
  run the seed's three speeds with --set walkers.0.speed=0.6|1.0|1.5 (seed 001
  §3.2.4), the events then meet the pair elsewhere.
duration: 76.0                  # the worker's route takes 75.6 s at 1.0 m/s (1 s ready, then 74.6 s)
orchard:
  kind: citrus
  rows: 4                       # rows at y = -6, -2, 2, 6: lanes centred at y = -4, 0 (start) and 4 (after the U-turn)
  first_row_y: -6.0
  row_spacing: [4.0, 4.0]       # seed 000 §2.1: 3.5–5.0 m; fixed, so lane centres do not depend on the seed
  plant_spacing: [1.4, 1.6]     # seed 000 §2.1: 0.8–2.0 m
  row_length: 30.0              # trees from x = 0 to 30; headland beyond for the U-turn
  trunk_height: [0.35, 0.50]    # seed 000 §2.1: main trunk 35–50 cm
  trunk_radius: [0.04, 0.07]
  crown_height: [1.4, 1.8]      # seed 000 §2.1: tiny crowns 1.5–2.0 m; the lidar plane (1.1 m) cuts them
  crown_radius: [0.5, 0.7]      # narrower than citrus-following, so gaps open between the crowns
  leaves_per_m3: 250            # as citrus-following, which the torso model was trained on (≈ 66 scans/s cast)
  leaf_size: 0.14               # leaf area density ≈ 2.1 m²/m³, a real citrus crown
  branches_per_tree: 3
  cross_alleys: [[22.5, 2.4]]   # a gap across every row at x = 22.5 (walker 3 crosses through it)
terrain:
  slope_deg: 3.0                # gentle slope (seed 000: hilly orchards 5–15°; a flatter block here)
  undulation: 0.03
  ridge_height: 0.25            # seed 000 §2.1: planting ridges 0.2–0.4 m high, 1.5–2.0 m wide
  ridge_width: 1.75
walkers:
  # Worker (target, id 0), lane y = 0, 1.0 m/s (seed 001 §3.2.4: 0.6, 1.0, 1.5 m/s). Picking stops: a side step
  # into the canopy (|y| = 1.6; the crowns reach in to |y| ≈ 1.3–1.5, so foliage partly hides her) and a pause
  # of 2.5–4 s. Times at 1.0 m/s: stop 1 (7.6, 1.6) 5.7–8.7 s, stop 2 (13.6, -1.6) 16.8–20.8 s, stop 3
  # (20.6, 1.6) 29.9–32.4 s, stop 4 (26.6, -1.6) 40.5–43.5 s; lane end x = 32 at 49.9 s; U-turn round the row
  # end (x ≤ 35.5) into lane y = 4, 49.9–58.5 s; stop 5 (26.4, 5.6) 65.2–68.2 s; end (21, 4) at 74.6 s.
  - id: 0
    path: [[3.0, 0.0], [7.0, 0.0], [7.6, 1.6], [8.4, 0.0], [13.0, 0.0], [13.6, -1.6], [14.4, 0.0],
           [20.0, 0.0], [20.6, 1.6], [21.4, 0.0], [26.0, 0.0], [26.6, -1.6], [27.4, 0.0], [32.0, 0.0],
           [34.5, 0.6], [35.5, 2.0], [34.5, 3.4], [32.0, 4.0],
           [27.0, 4.0], [26.4, 5.6], [25.6, 4.0], [21.0, 4.0]]
    speed: 1.0
    pauses: {0: 1.0, 2: 3.0, 5: 4.0, 8: 2.5, 11: 3.0, 19: 3.0}  # 0: ready beside the robot for 1 s (the lock), then off
  # Distractor: picker in the neighbouring lane (y = -4), seen through the crowns of row y = -2. She picks on
  # the far side of the worker's stop-2 tree at (13.8, -2.8), 15.7–21.7 s: 1.2 m from the worker, through foliage.
  - id: 1
    path: [[5.0, -4.0], [13.0, -4.0], [13.8, -2.8], [14.6, -4.0], [24.0, -4.0], [28.0, -4.0]]
    speed: 0.6
    pauses: {2: 6.0, 4: 5.0}
  # Distractor: a look-alike of the worker (body_like: same sizes and reflectivity; seed 001 §3.2.4, visually
  # similar outfits) walks towards the robot down the same lane at y = -1.0, 1.2 m/s, appearing at the lane's
  # far end at 11.3 s: passes the worker at t ≈ 24.9 s (x ≈ 16.7, 1.0 m aside), then the robot at t ≈ 25.8 s
  # (x ≈ 14.8, ~0.2 m from its side), and leaves the orchard at x = -3 (gone at 41.3 s).
  - id: 2
    path: [[33.0, -1.0], [-3.0, -1.0]]
    speed: 1.2
    start_time: 11.3
    appear: false
    leave: true
    body_like: 0
  # Distractor: crosses lane y = 0 through the cross alley at x = 22.5 between robot and worker (1.2 m/s):
  # at y = 0 at t ≈ 35.7 s, right behind the worker (x ≈ 22.95), ~0.75 m before the robot's bumper; gone at 42.8 s.
  - id: 3
    path: [[22.5, -6.5], [22.5, 8.5]]
    speed: 1.2
    start_time: 30.3
    appear: false
    leave: true
  # Intrusion: a person steps out of the canopy of row y = 6 into lane y = 4 just behind the worker, in front of
  # the robot (which drives towards -x here): appears at 61.0 s at (29.0, 5.5) at the crown edge, enters the
  # robot's corridor (|y - 4| < 0.45 + 0.2) ~0.7 m ahead of its bumper at ~61.9 s, stands at (29.0, 4.4)
  # (0.4 m from the path, ~0.3 m behind the worker's back then) 62.1–64.6 s, steps back and is gone at 65.8 s.
  - id: 4
    path: [[29.0, 5.5], [29.0, 4.4], [29.0, 5.6]]
    speed: 1.0
    start_time: 61.0
    pauses: {1: 2.5}
    appear: false
    leave: true
movers:
  # Intrusion: a stack of fruit crates (1.24 m, above the lidar plane; a single crate would pass under it) on a
  # hand truck, standing under the canopy of row y = -2 at (11.0, -1.6), is pushed across the lane at 0.8 m/s
  # right behind the worker (seed 001 §3.2.4: obstacles appear in front of the robot; §2.2.2: fruit crates).
  # Starts at 12.4 s; enters the robot's corridor (|y| < 0.45) at ~13.5 s, ~0.8 m ahead of its bumper; blocks
  # the lane centre 14.4–15.9 s; clears the corridor at ~16.8 s and stays under the canopy at (11.0, 1.6).
  - kind: fruit_crate
    path: [[11.0, -1.6], [11.0, 0.0], [11.0, 1.6]]
    speed: 0.8
    start_time: 12.4
    pauses: {1: 1.5}
clutter:                        # seed 000 Table 6 / seed 001 §2.2.2: crates and cabinets along the rows
  - {kind: fruit_crate, x: 5.0, y: 1.55, yaw_deg: 5}
  - {kind: fruit_crate, x: 17.0, y: -1.55, yaw_deg: -8}
  - {kind: small_cabinet, x: 29.0, y: 1.5}
robot:
  mode: external                # closed loop: (v, ω) from the following controller under test
  start: [1.0, 0.0, 0.0]        # 2 m behind the worker, facing down the lane
  size: [1.2, 0.9, 0.5]         # seed 000 Table 1: 1200 × 900 mm tracked base (as citrus-following)
  track_width: 0.9
  max_speed: 1.8                # above the fastest worker (seed 001: 1.5 m/s), to catch up
  command_latency: 0.05
  max_decel: 2.5               # brakes harder than it accelerates: 1.5 m/s stops in 0.45 m (seed 001 §2.3.2)
lidar:
  profile: rplidar_s2
  xyz: [0.0, 0.0, 1.1]          # seed 000 §4.1: centre line, 1.1 m above the ground
