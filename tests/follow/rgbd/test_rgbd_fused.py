"""Lidar + camera following (issue 9): a lidar person projected into the image (pinhole, by hand), the camera's
embeddings as the verifier's signatures, and the pseudo-laser's obstacles merged with the lidar's."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.fused import FusedFollower, person_box
from tests.follow.rgbd.synthetic_rgbd import (CAMERA, KHAKI, WHITE, FakeKeypoints, FakeVerifier, Solid, frame,
                                              person, true_box)
from tests.follow.synthetic import segment_scan, track

FX = FY = 615.0
CX, CY = 319.5, 239.5
PITCH = np.radians(3.0)
LASER_X = 0.2  # the laser 0.2 m ahead of base_link


def project(p) -> tuple[float, float, float]:
    """Pixel (u, v) and optical depth of a base_link point for the camera at (0.6, 0, 1.0) pitched 3° down, by
    hand: optical z = camera_link x = (cos p, 0, −sin p), optical x = −y,
    optical y = −camera_link z = −(sin p, 0, cos p)."""
    d = np.asarray(p, float) - (0.6, 0.0, 1.0)
    zo = d[0] * np.cos(PITCH) - d[2] * np.sin(PITCH)
    xo, yo = -d[1], -(d[0] * np.sin(PITCH) + d[2] * np.cos(PITCH))
    return CX + FX * xo / zo, CY + FY * yo / zo, zo


def test_person_box_is_the_pinhole_projection_of_a_standing_person():
    x, y = 4.0, 0.5
    box = person_box(CAMERA, np.array([x, y]))
    r = np.hypot(x, y)
    side = np.array([-y, x]) / r * 0.275  # 0.55 m across the line of sight
    pts = [project((x + s * side[0], y + s * side[1], z)) for s in (1, -1) for z in (0.0, 1.75)]
    u, v = [p[0] for p in pts], [p[1] for p in pts]
    assert box.x == pytest.approx(min(u), abs=1e-6) and box.x + box.w == pytest.approx(max(u), abs=1e-6)
    assert box.y == pytest.approx(min(v), abs=1e-6) and box.y + box.h == pytest.approx(max(v), abs=1e-6)
    z = project((x, y, 0.875))[2]  # ≈ 3.36 m along the optical axis
    assert box.h == pytest.approx(FY * 1.75 / z, rel=0.02)  # ≈ 320 px
    # left of the centre column; the two sides are at different depths, which shifts the box's middle ≈ 1 px
    assert box.centre[0] == pytest.approx(CX - FX * y / z, abs=1.5)
    assert box.centre[0] < CX - 85
    # against the rendered box person (0.5 m wide, its front face 0.15 m nearer): mostly the same pixels
    _, labels = frame(person(x, y))
    assert box.iou(true_box(labels, 1)) > 0.8
    # behind the camera, beside the robot, or far out of the view: no box
    assert person_box(CAMERA, np.array([-2.0, 0.0])) is None
    assert person_box(CAMERA, np.array([0.5, 3.0])) is None
    assert person_box(CAMERA, np.array([3.0, 12.0])) is None


@pytest.fixture()
def fused():
    pytest.importorskip("cv2", reason="needs pomona[rgbd] (OpenCV) for the HueSat embedder")
    from pomona.follow.rgbd.embed import HueSatEmbedder

    return FusedFollower("torso", CAMERA, rgbd_config=RgbdFollowConfig(), laser_in_base=(LASER_X, 0.0, 0.0),
                         embedder=HueSatEmbedder(), keypoints=FakeKeypoints(), verifier=FakeVerifier())


def test_signatures_are_embeddings_of_the_tracks_in_view(fused):
    solids = person(4.0, 0.5, label=1) + person(4.5, -0.8, label=2, shirt=WHITE, trousers=KHAKI)
    f, labels = frame(solids, stamp_ns=0)
    fused.on_frame(f)
    tracks = [track(1, 4.0 - LASER_X, 0.5), track(2, 4.5 - LASER_X, -0.8), track(3, -2.0, 0.0),  # 3: behind
              track(4, 3.0, 0.0, misses=2)]  # 4: coasting, not seen by this scan
    sigs = fused._camera_signatures(segment_scan([], stamp_ns=50_000_000), tracks)
    assert sorted(sigs) == [1, 2] and fused.camera_signatures == 2
    emb = fused.embedder
    np.testing.assert_allclose(sigs[1], emb.embed(f.rgb, f.depth, person_box(CAMERA, np.array([4.0, 0.5]))))
    assert float(sigs[1] @ sigs[2]) < 0.85  # red / denim against white / khaki
    assert float(sigs[1] @ emb.embed(f.rgb, f.depth, true_box(labels, 1))) > 0.95  # the worker's own silhouette
    # a frame 200 ms older than the scan (> 150 ms) is stale: no signatures, the lock stays lidar-only
    assert fused._camera_signatures(segment_scan([], stamp_ns=200_000_000), tracks) == {}
    # the keypoint check gates the embedding (seed: head and feet visible)
    fused.keypoints = FakeKeypoints(ok=False)
    assert fused._camera_signatures(segment_scan([], stamp_ns=50_000_000), tracks) == {}


def test_joined_signatures_carry_the_lidar_part_and_nan_where_the_camera_has_none(fused):
    """``_signatures`` joins each track's lidar signature (3) and embedding (D); a stale frame leaves NaN."""
    solids = person(4.0, 0.5, label=1)
    f, labels = frame(solids, stamp_ns=0)
    fused.on_frame(f)
    tracks = [track(1, 3.4, 0.5)]
    scan = segment_scan([], stamp_ns=50_000_000)
    joined = fused._signatures(scan, tracks)
    cam = fused._camera_signatures(scan, tracks)
    dim = fused.embedder.dim
    assert sorted(joined) == [1] and joined[1].shape == (3 + dim,)
    np.testing.assert_allclose(joined[1][3:], cam[1])
    assert np.all(np.isnan(joined[1][:3]))  # no scan points near it: no lidar part
    stale = fused._signatures(segment_scan([], stamp_ns=400_000_000), tracks)
    assert all(np.all(np.isnan(v[3:])) for v in stale.values())


def test_fused_verifier_camera_first_then_lidar_in_camera_units():
    """With embeddings the camera decides; without (keypoint check failed) the lidar decides, its distance scaled
    by camera_limit / lidar_limit so the lock's thresholds hold for both."""
    from pomona.follow.config import VerifierConfig
    from pomona.follow.rgbd.fused import FusedVerifier
    from pomona.follow.verify import LidarVerifier
    from tests.follow.rgbd.synthetic_rgbd import FakeVerifier

    cam = FakeVerifier(accept=False)
    lid = LidarVerifier(VerifierConfig(min_history=2))
    v = FusedVerifier(lid, cam, 4, camera_limit=0.1)
    sig = np.array([0.45, 0.25, np.nan, 1.0, 0.0, 0.0, 0.0])
    for _ in range(5):
        v.learn(sig)
    assert len(cam.learned) == 5 and lid.ready()
    assert v.verify([sig]).accepted is False and cam.calls == [(1, 1.0)]  # the camera decided
    no_cam = np.r_[sig[:3], np.full(4, np.nan)]
    out = v.verify([no_cam, no_cam, no_cam])
    assert out.accepted and out.distance == pytest.approx(0.0, abs=1e-9) and len(cam.calls) == 1
    far = np.r_[[0.9, 0.6, np.nan], np.full(4, np.nan)]  # twice as wide and deep: rejected by the lidar
    out = v.verify([far])
    raw = lid.verify([far[:3]])
    assert not out.accepted and out.distance == pytest.approx(raw.distance * 0.1 / VerifierConfig().max_distance)


def test_obstacles_merge_what_only_the_camera_sees(fused):
    """A board 0.6 m wide, 1.15–2.0 m high (above the lidar's plane at 1.1 m), 0.8 m ahead of the front edge."""
    front = LASER_X + fused.config.front_offset  # the front edge in base_link: 0.8 m
    board = [Solid((front + 0.8, -0.3, 1.15), (front + 0.85, 0.3, 2.0), (90, 60, 40), 9)]
    f, _ = frame(board, stamp_ns=0)
    scan = segment_scan([((-3.0, -5.0), (-3.0, 5.0))], stamp_ns=50_000_000)  # the lidar sees only a wall behind
    fused._pts = scan.points()
    lidar = super(FusedFollower, fused)._obstacles(scan, None)
    assert not lidar.emergency and lidar.count == 0
    assert not fused._obstacles(scan, None).emergency  # no frame yet
    fused.on_frame(f)
    obs = fused._obstacles(scan, None)
    assert obs.emergency and obs.count == 1 and obs.free == pytest.approx(0.8, abs=0.01)
    # one pseudo-laser point per column it covers: 0.6 m at 1.0 m from the camera, seen widest at the image's top
    # row (1.45 m high, optical depth 1.0 cos 3° − 0.45 sin 3° = 0.975 m)
    assert obs.sizes[0] == pytest.approx(FX * 0.6 / 0.975, abs=3)
    np.testing.assert_allclose(obs.centroids[0], [front + 0.8 - LASER_X, 0.0], atol=0.01)  # in the laser frame
    assert obs.invalid_fraction == lidar.invalid_fraction  # the lidar's (the camera may be blinded)
    # the board as the target (all of it within target_clearance 0.45 m of its centre): not an obstacle
    assert not fused._obstacles(scan, np.array([front + 0.8 - LASER_X, 0.0])).emergency
    # a stale frame is not used
    late = segment_scan([((-3.0, -5.0), (-3.0, 5.0))], stamp_ns=400_000_000)
    assert not fused._obstacles(late, None).emergency
