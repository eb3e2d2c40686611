"""Row navigation with a rolling 2D lidar (seed 004: 3D assembly, motion compensation, the navigation line).

* :mod:`~pomona.rows.plan` — the design calculator of §2.2 (eqs. 1–11)
* :mod:`~pomona.rows.timesync` — the servo angle per beam (eq. 14)
* :mod:`~pomona.rows.assemble` — 2D → 3D with the lidar-to-servo extrinsics (eqs. 12–13)
* :mod:`~pomona.rows.calibrate`, :mod:`~pomona.rows.halves`, :mod:`~pomona.rows.calibrate_run` — the extrinsics from
  one revolution (§3.1.1): the loop, the half revolutions' planes and pairs, a recording
* :mod:`~pomona.rows.sweeps` — roll sweeps (frames) from the encoder's turning points
* :mod:`~pomona.rows.odometry`, :mod:`~pomona.rows.deskew` — wheels + IMU motion and compensation (eqs. 15–22)
* :mod:`~pomona.rows.frames` — the streaming assembler: encoder, wheels, IMU, scans in; frames out
* :mod:`~pomona.rows.ground` — Patchwork++ ground removal and the body pass-through (§2.5.1)
* :mod:`~pomona.rows.lines` — lines, the row split and the prediction (eqs. 23–25, 30)
* :mod:`~pomona.rows.vertical` — PCA verticality of each point's neighbourhood (eqs. 26–28)
* :mod:`~pomona.rows.ransac` — RANSAC row lines (eq. 29)
* :mod:`~pomona.rows.navline` — one frame to its navigation line, the state between frames
* :mod:`~pomona.rows.recording`, :mod:`~pomona.rows.pipeline`, :mod:`~pomona.rows.report` — recordings and outputs
"""
