# Intel RealSense D435 colour stream at 640×480, 30 Hz, with depth aligned to it (rs.align) — seed 001 §2.1/§2.2.1.
# The D400 datasheet gives the colour sensor (OV2740) a 69° × 42° field of view; the 640×480 mode keeps the
# 42° vertical view, so f = 240 / tan(21°) ≈ 625 px. A unit's factory calibration (rs-enumerate-devices -c,
# or /camera/color/camera_info) typically reads fx ≈ fy ≈ 615 px (42.6° vertical, 55° horizontal) with the
# principal point within a few px of the centre; the values below are these nominal figures — replace them
# with your camera's own (CameraModel.from_camera_info reads them from a bag). The colour stream has zero
# distortion. Seed 001 runs 1280×720 (fx ≈ fy ≈ 922, cx ≈ 639.5, cy ≈ 359.5 for the same lens).
# Mount: at the robot's front edge (seed 001 Fig. 2; FollowConfig.front_offset = 0.6 m ahead of base_link),
# 1.0 m above the ground (ours: torso height of a walking worker), looking straight ahead.
name: realsense_d435
model: Intel RealSense D435 (colour, depth aligned)
width: 640
height: 480
fx: 615.0
fy: 615.0
cx: 319.5
cy: 239.5
xyz: [0.6, 0.0, 1.0]
rpy_deg: [0.0, 0.0, 0.0]
rate_hz: 30
source: "Intel RealSense D400 series datasheet (colour FOV 69°×42°); typical D435 factory calibration at 640×480; seed 001 §2.1"
