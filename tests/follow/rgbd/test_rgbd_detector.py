"""Person detectors (seed 001 §2.2.1): NMS against OpenCV, the depth detector on hand-built depth images,
and both detectors on rendered MuJoCo people whose true boxes come from the walkers' positions."""

from __future__ import annotations

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2", reason="needs pomona[rgbd] (OpenCV)")

from pomona.errors import InputError  # noqa: E402
from pomona.follow.rgbd.box import Box  # noqa: E402
from pomona.follow.rgbd.detector import (  # noqa: E402
    DepthDetectorConfig,
    DepthPeopleDetector,
    DetectorConfig,
    HogConfig,
    HogPeopleDetector,
    PersonDetector,
    make_detector,
    nms,
)

# a 640×480 camera with a 58° vertical field of view (the simulated RealSense), 1.0 m above a level ground
F = 240.0 / np.tan(np.radians(29.0))
CX, CY, CAM_H = 319.5, 239.5, 1.0


def test_nms_matches_opencv():
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 200, (60, 2))
    wh = rng.uniform(20, 80, (60, 2))
    boxes = np.column_stack((xy, wh)).round()
    scores = rng.random(60)
    ref = cv2.dnn.NMSBoxes(boxes.astype(int).tolist(), scores.tolist(), 0.0, 0.3)
    assert sorted(nms(boxes, scores, 0.3).tolist()) == sorted(np.ravel(ref).tolist())
    # hand case: two boxes overlapping by IoU 1/3 and a separate one
    b = np.array([[0, 0, 10, 10], [5, 0, 10, 10], [50, 50, 10, 10]], float)
    assert nms(b, [0.9, 0.8, 0.1], 0.3).tolist() == [0, 2]
    assert nms(b, [0.9, 0.8, 0.1], 0.34).tolist() == [0, 1, 2]


# ---------------------------------------------------------------- depth detector on hand-built depth images

def ground_depth(h: int = 480, w: int = 640) -> np.ndarray:
    """Depth of a level ground ``CAM_H`` below a level camera: ``z = CAM_H · f / (v − cy)`` below the horizon."""
    v = np.arange(h, dtype=float)[:, None] - CY
    z = np.where(v > 0, CAM_H * F / np.maximum(v, 1e-9), 0.0)
    return np.repeat(z, w, axis=1).astype(np.float32)


def paint(depth: np.ndarray, x: float, z: float, width: float, top: float, bottom: float = 0.0,
          legs_gap: float = 0.0) -> Box:
    """Paint an upright plane ``width`` wide from ``bottom`` to ``top`` (m above the ground) centred ``x`` m right,
    at depth ``z``; ``legs_gap`` cuts a gap (m wide) below 0.85 m. Returns its true pixel box."""
    u0, u1 = CX + F * (x - width / 2) / z, CX + F * (x + width / 2) / z
    v0, v1 = CY + F * (CAM_H - top) / z, CY + F * (CAM_H - bottom) / z
    uu, vv = np.meshgrid(np.arange(depth.shape[1]), np.arange(depth.shape[0]))
    inside = (uu >= u0) & (uu < u1) & (vv >= v0) & (vv < v1)
    if legs_gap > 0:
        g0, g1 = CX + F * (x - legs_gap / 2) / z, CX + F * (x + legs_gap / 2) / z
        inside &= ~((uu >= g0) & (uu < g1) & (vv > CY + F * (CAM_H - 0.85) / z))
    depth[inside & ((depth == 0) | (depth > z))] = z
    return Box.from_corners(u0, v0, u1, v1)


def person(depth, x, z, height=1.75):
    """A person-like silhouette: a 0.5 m wide body with a 0.2 m gap between the legs (fills ~80 % of its box)."""
    return paint(depth, x, z, 0.5, height, legs_gap=0.2)


def test_depth_detector_finds_people_and_rejects_other_shapes():
    d = ground_depth()
    truth = [person(d, -1.0, 4.0), person(d, 0.8, 6.0, height=1.6)]
    paint(d, 2.0, 3.0, 0.5, 1.24)  # a crate stack: too low
    paint(d, -2.5, 7.0, 0.15, 1.6)  # a trunk: too thin
    paint(d, 0.0, 7.9, 1.5, 3.0)  # a wall behind: too wide and too tall
    paint(d, 3.0, 5.0, 0.6, 1.8, bottom=0.6)  # floating (a branch, a sign): does not reach the ground
    det = DepthPeopleDetector(DepthDetectorConfig(camera_height=CAM_H), F, F, CX, CY)
    found = det.detect(None, d)
    assert len(found) == 2
    for t in truth:
        best = max(found, key=lambda p: p.box.iou(t))
        assert best.box.iou(t) > 0.85, (best.box, t)
        assert 0.1 <= best.score <= 1.0
    # the 1.75 m person scores higher than the 1.6 m one (nearer the typical height)
    assert found[0].box.iou(truth[0]) > 0.85


def test_depth_detector_holds_with_holes_and_step_one():
    d = ground_depth()
    t = person(d, 0.0, 5.0)
    rng = np.random.default_rng(0)
    d[rng.random(d.shape) < 0.2] = 0.0  # a fifth of the pixels without depth
    for step in (1, 2, 3):
        found = DepthPeopleDetector(DepthDetectorConfig(step=step), F, F, CX, CY).detect(None, d)
        assert len(found) == 1 and found[0].box.iou(t) > 0.8, (step, found)


def pitched_scene(pitch_deg: float, fwd: float = 4.0, width: float = 0.5, top: float = 1.75):
    """Depth seen by a camera ``CAM_H`` up, pitched down by ``pitch_deg``: level ground plus an upright plate
    ``width`` × ``top`` m at ``fwd`` m ahead (centred). Returns the depth and the plate's pixel bounding box.

    Ray of pixel (u, v) in the optical frame: ``(xr, yr, 1) · z`` with ``xr = (u − cx)/f``, ``yr = (v − cy)/f``;
    with the pitch ``p`` its height is ``CAM_H − z (yr cos p + sin p)`` and its forward distance
    ``z (cos p − yr sin p)``: the ground is hit at ``z = CAM_H / (yr cos p + sin p)``, the plate at
    ``z = fwd / (cos p − yr sin p)``.
    """
    p = np.radians(pitch_deg)
    xr = (np.arange(640, dtype=float)[None, :] - CX) / F
    yr = (np.arange(480, dtype=float)[:, None] - CY) / F
    den = yr * np.cos(p) + np.sin(p)
    z_ground = np.where(den > 1e-6, CAM_H / np.maximum(den, 1e-6), np.inf) * np.ones_like(xr)
    z_plate = fwd / (np.cos(p) - yr * np.sin(p)) * np.ones_like(xr)
    h = CAM_H - z_plate * den
    hit = (np.abs(xr * z_plate) <= width / 2) & (h >= 0) & (h <= top) & (z_plate < z_ground)
    z = np.where(hit, z_plate, z_ground)
    z[~np.isfinite(z) | (z > 20)] = 0.0
    rows, cols = np.nonzero(hit)
    return z.astype(np.float32), Box.from_corners(cols.min(), rows.min(), cols.max() + 1, rows.max() + 1)


def test_depth_detector_uses_the_camera_pitch():
    d, truth = pitched_scene(10.0)
    legs = (np.abs(np.arange(640)[None, :] - CX) < 0.2 * truth.w) & (np.arange(480)[:, None] > truth.centre[1])
    d[legs & (np.arange(480)[:, None] < truth.y + truth.h)] = 0.0  # a gap between the legs (no depth there)
    pitched = DepthPeopleDetector(DepthDetectorConfig(camera_pitch_deg=10.0), F, F, CX, CY).detect(None, d)
    assert len(pitched) == 1 and pitched[0].box.iou(truth) > 0.9, (pitched, truth)
    # a level model misjudges every height by z·sin(10°) (0.7 m at 4 m): the plate floats, the ground rises
    level = DepthPeopleDetector(DepthDetectorConfig(), F, F, CX, CY).detect(None, d)
    assert all(p.box.iou(truth) < 0.5 for p in level)


def test_depth_detector_errors():
    with pytest.raises(InputError, match="intrinsics"):
        DepthPeopleDetector(None, 0.0, F, CX, CY)
    det = DepthPeopleDetector(None, F, F, CX, CY)
    with pytest.raises(InputError, match="depth"):
        det.detect(np.zeros((480, 640, 3), np.uint8))
    with pytest.raises(InputError, match="depth"):
        det.detect(None, np.zeros((480, 640, 3)))
    assert det.detect(None, np.zeros((480, 640), np.float32)) == []  # no depth at all: nobody
    with pytest.raises(InputError, match="intrinsics"):
        make_detector(DetectorConfig(kind="depth"))
    assert isinstance(make_detector(DetectorConfig(kind="depth"), fx=F, fy=F, cx=CX, cy=CY), DepthPeopleDetector)
    assert isinstance(make_detector(), HogPeopleDetector)
    with pytest.raises(InputError, match="colour"):
        HogPeopleDetector().detect(None, np.zeros((480, 640), np.float32))


# ---------------------------------------------------------------- both detectors on rendered MuJoCo people

CAM_XYZ = (0.55, 0.0, 1.0)


def render_yard(times, walkers=True):
    """Render ``follow-yard`` (robot at the origin) at ``times``: ``[(rgb, depth, true boxes)]`` and K."""
    from pomona.sim.camera import CameraConfig, CameraRenderer, intrinsics  # first: pomona.sim picks the GL backend
    from pomona.sim.recorder import Simulation
    from pomona.sim.scenario import load_scenario

    cam = CameraConfig(name="camera", xyz=CAM_XYZ, rate_hz=15)
    scn = load_scenario("follow-yard")
    update = {"cameras": [cam]} | ({} if walkers else {"walkers": []})
    sim = Simulation(scn.model_copy(update=update), 0, 12.0)
    try:
        renderer = CameraRenderer(sim.world, cam)
    except Exception as exc:  # pragma: no cover - machines without OSMesa/EGL
        pytest.skip(f"no offscreen rendering here: {exc}")
    K = intrinsics(cam)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    out = []
    with renderer:
        for t in times:
            sim.pose_world(t)
            rgb, depth = renderer.render()
            boxes = {}
            for w in sim.world.walkers:  # camera looks along +x from (0.55, 0, 1.0): optical z = x − 0.55, x = −y
                px, py = w.script.position(t)
                z, x = px - CAM_XYZ[0], -py
                boxes[w.id] = Box.from_corners(cx + fx * (x - 0.25) / z, cy + fy * (CAM_XYZ[2] - w.body.height) / z,
                                               cx + fx * (x + 0.25) / z, cy + fy * CAM_XYZ[2] / z)
            out.append((rgb, depth, boxes))
    return out, (fx, fy, cx, cy)


@pytest.fixture(scope="module")
def yard():
    """t = 2.0 s: the worker 2.6 m ahead, alone in range; t = 4.5 s: worker (5.1 m) and distractor (6.0 m)."""
    return render_yard([2.0, 4.5])


def centre_error(a: Box, b: Box) -> float:
    return float(np.hypot(*np.subtract(a.centre, b.centre)))


def test_depth_detector_on_two_rendered_people(yard):
    frames, (fx, fy, cx, cy) = yard
    rgb, depth, truth = frames[1]
    found = DepthPeopleDetector(DepthDetectorConfig(camera_height=CAM_XYZ[2]), fx, fy, cx, cy).detect(rgb, depth)
    assert len(found) == 2
    for t in truth.values():
        best = max(found, key=lambda p: p.box.iou(t))
        assert best.box.iou(t) > 0.65 and centre_error(best.box, t) < 0.1 * t.h, (best.box, t)


def test_hog_on_two_rendered_people(yard):
    frames, _ = yard
    rgb, depth, truth = frames[1]
    det = HogPeopleDetector(HogConfig(scale=1.0))  # 150 px tall people: below the half-size window's reach
    assert isinstance(det, PersonDetector)
    found = det.detect(rgb, depth)
    assert len(found) == 2
    for t in truth.values():
        best = min(found, key=lambda p: centre_error(p.box, t))
        assert centre_error(best.box, t) < 0.15 * t.h and best.box.iou(t) > 0.5, (best.box, t)
        assert 0.5 <= best.score <= 1.0  # logistic of a positive SVM margin


def test_hog_at_half_size_finds_the_near_worker(yard):
    frames, _ = yard
    rgb, _, truth = frames[0]
    found = HogPeopleDetector().detect(rgb)  # default: 320×240
    assert len(found) == 1
    assert found[0].box.iou(truth[0]) > 0.6


def test_no_detection_without_people():
    frames, (fx, fy, cx, cy) = render_yard([2.0, 4.5], walkers=False)  # trunks and the crate stack only
    hog = HogPeopleDetector(HogConfig(scale=1.0))
    depth_det = DepthPeopleDetector(None, fx, fy, cx, cy)
    for rgb, depth, _ in frames:
        assert hog.detect(rgb) == []
        assert depth_det.detect(rgb, depth) == []
