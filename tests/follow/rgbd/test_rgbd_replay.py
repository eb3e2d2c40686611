"""Colour + depth pairing, and `pomona follow replay --sensor rgbd` on a recorded closed-loop run (seed 001)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.cli.main import app
from pomona.errors import InputError
from pomona.follow.rgbd.camera import CameraModel, mount_from_optical
from pomona.follow.rgbd.pairing import FramePairer, depth_metres
from pomona.types import Image

runner = CliRunner()
RGB = np.zeros((4, 6, 3), np.uint8)
DEPTH = np.ones((4, 6), np.float32)
MS = 1_000_000


def test_pairs_form_in_either_order_and_carry_the_colour_stamp():
    p = FramePairer(tolerance_ns=10 * MS)
    assert p.add_colour(100 * MS, RGB) == []
    (f,) = p.add_depth(104 * MS, DEPTH)
    assert f.stamp_ns == 100 * MS and p.pending == 0
    assert p.add_depth(200 * MS, DEPTH) == []  # depth first this time
    (g,) = p.add_colour(198 * MS, RGB + 1)
    assert g.stamp_ns == 198 * MS and g.rgb[0, 0, 0] == 1
    assert p.unpaired == 0


def test_the_nearest_depth_is_taken_and_halves_left_behind_are_counted():
    p = FramePairer(tolerance_ns=10 * MS)
    p.add_depth(95 * MS, DEPTH * 1)
    p.add_depth(99 * MS, DEPTH * 2)
    (f,) = p.add_colour(100 * MS, RGB)
    assert f.depth[0, 0] == 2.0  # 1 ms away, not 5
    assert p.unpaired == 1  # the 95 ms depth can never pair now
    assert p.add_colour(130 * MS, RGB) == []  # no depth within 10 ms
    assert p.add_depth(50 * MS, DEPTH) == []  # older than the last frame: late, dropped
    assert p.unpaired == 2
    (g,) = p.add_depth(131 * MS, DEPTH)
    assert g.stamp_ns == 130 * MS


def test_a_colour_image_without_depth_is_dropped_once_a_newer_frame_pairs():
    p = FramePairer(tolerance_ns=5 * MS)
    p.add_colour(100 * MS, RGB)  # its depth never comes
    p.add_colour(133 * MS, RGB)
    (f,) = p.add_depth(133 * MS, DEPTH)
    assert f.stamp_ns == 133 * MS and p.unpaired == 1 and p.pending == 0


def test_pending_halves_are_bounded_and_a_stream_restart_clears_them():
    p = FramePairer(tolerance_ns=MS, max_pending=3)
    for k in range(5):
        p.add_colour(k * 100 * MS, RGB)
    assert p.pending == 3 and p.unpaired == 2
    p.add_depth(400 * MS, DEPTH)  # pairs with the newest colour image; the two older ones are left behind
    assert p.pending == 0 and p.unpaired == 4
    p.add_colour(10 * MS, RGB)  # more than a second back? no: 390 ms back, a late half
    assert p.unpaired == 5
    p2 = FramePairer(tolerance_ns=MS)
    p2.add_colour(5 * 10**9, RGB)
    p2.add_depth(5 * 10**9, DEPTH)
    assert p2.add_colour(10 * MS, RGB) == [] and p2.pending == 1  # 5 s back: a new stream, taken
    (f,) = p2.add_depth(10 * MS, DEPTH)
    assert f.stamp_ns == 10 * MS


def test_frames_go_forward_a_colour_image_at_or_before_the_last_frame_is_late():
    p = FramePairer(tolerance_ns=10 * MS)
    p.add_colour(100 * MS, RGB)
    assert len(p.add_depth(100 * MS, DEPTH)) == 1
    assert p.add_colour(95 * MS, RGB) == [] and p.add_colour(100 * MS, RGB) == []  # before / at the last frame
    assert p.add_depth(92 * MS, DEPTH) == []  # within the tolerance: kept, it could still pair with a later colour
    assert p.unpaired == 2 and p.pending == 1
    (f,) = p.add_colour(101 * MS, RGB)
    assert f.stamp_ns == 101 * MS  # never a frame stamped before the previous one


def test_after_a_restart_the_old_streams_stragglers_give_way_to_the_new_stream():
    """The colour stream restarts at 0 while six depth images of the old stream (about 60 s) are still in flight:
    the pairing starts anew, the stragglers wait longest and are dropped first, and the new stream pairs."""
    p = FramePairer(tolerance_ns=5 * MS, max_pending=4)
    p.add_colour(60 * 10**9, RGB)
    assert len(p.add_depth(60 * 10**9, DEPTH)) == 1
    assert p.add_colour(0, RGB) == []  # 60 s back: a new stream
    for k in range(6):
        p.add_depth(60 * 10**9 + (k + 1) * 66 * MS, DEPTH)  # the old stream's last depth images arrive late
    frames = []
    for k in range(1, 6):
        frames += p.add_colour(k * 66 * MS, RGB)
        frames += p.add_depth(k * 66 * MS, DEPTH)
    assert [f.stamp_ns for f in frames] == [k * 66 * MS for k in range(1, 6)]


def test_clear_counts_the_waiting_halves():
    p = FramePairer()
    p.add_colour(0, RGB)
    p.add_colour(50 * MS, RGB)
    p.clear()
    assert p.unpaired == 2 and p.pending == 0


def test_a_depth_image_not_aligned_to_colour_is_a_clear_error_and_the_next_pair_works():
    p = FramePairer()
    p.add_colour(0, RGB)
    with pytest.raises(InputError, match="not aligned to colour"):
        p.add_depth(0, np.ones((2, 3), np.float32))
    assert p.pending == 0 and p.unpaired == 2
    p.add_colour(50 * MS, RGB)
    assert len(p.add_depth(50 * MS, DEPTH)) == 1
    with pytest.raises(ValueError):
        FramePairer(tolerance_ns=-1)


def test_depth_encodings():
    mm = Image(0, "c", np.array([[1500, 0]], np.uint16), "16UC1")
    np.testing.assert_allclose(depth_metres(mm), [[1.5, 0.0]])
    with pytest.raises(InputError, match="32FC1"):
        depth_metres(Image(0, "c", np.zeros((1, 2), np.uint8), "mono8"))


@pytest.mark.parametrize("rpy", [(0.0, 3.0, 0.0), (2.0, -10.0, 35.0), (0.0, 0.0, -90.0)])
def test_the_mount_from_the_optical_frame_inverts_the_camera_model(rpy):
    """The optical frame's pose in base_link (what TF holds) back to camera_link's xyz and rpy gives the same model."""
    cam = CameraModel.from_K(np.array([[600.0, 0, 320], [0, 600, 240], [0, 0, 1]]), 640, 480, (0.6, 0.1, 1.0), rpy)
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = cam._R, cam._t
    xyz, back = mount_from_optical(m)
    np.testing.assert_allclose(xyz, (0.6, 0.1, 1.0))
    np.testing.assert_allclose(back, rpy, atol=1e-9)


@pytest.fixture(scope="module")
def rgbd_run(tmp_path_factory):
    """A 2 s closed-loop RGB-D run written with --out, and its report."""
    d = tmp_path_factory.mktemp("rgbd")
    res = runner.invoke(app, ["follow", "sim", "follow-rgbd", "--sensor", "rgbd", "--duration", "2", "--json",
                              str(d / "r.json"), "--out", str(d / "run.mcap"), "-q"])
    assert res.exit_code == 0, res.output
    return d / "run.mcap", json.loads((d / "r.json").read_text())


def test_the_rgbd_run_mcap_holds_the_camera_odometry_and_the_mount(rgbd_run):
    from pomona.io.reader import open_recording

    bag, report = rgbd_run
    with open_recording(bag) as rec:
        topics = rec.topics
        assert {"/camera/color/image_raw", "/camera/depth/image_raw", "/camera/color/camera_info", "/odom",
                "/tf_static", "/cmd_vel", "/follow/state"} <= set(topics)
        assert "/scan" not in topics
        assert topics["/camera/color/image_raw"].count == topics["/camera/depth/image_raw"].count == report["frames"]
        m = rec.tf_buffer().lookup("base_link", "camera_optical_frame")
        assert m.position[0] > 0.3  # the camera at the front
        depth = next(rec.images("/camera/depth/image_raw"))
        assert depth.encoding == "32FC1" and depth.data.shape == (480, 640)


def test_replay_reproduces_the_closed_loop_states_and_targets(rgbd_run, tmp_path):
    """Offline on the recorded run (receive time = stamp instead of stamp + 30 ms): the same state on every frame
    and the target within 2 cm of the one the closed loop published."""
    from pomona.io.reader import open_recording

    bag, _ = rgbd_run
    out = tmp_path / "t.csv"
    res = runner.invoke(app, ["follow", "replay", str(bag), "--sensor", "rgbd", "--odom-topic", "/odom",
                              "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "0 unpaired images, 0 without a pose" in res.output
    rows = list(csv.DictReader(open(out)))
    assert list(rows[0]) == ["stamp_ns", "x", "y", "state"]
    with open_recording(bag) as rec:
        states = [m.msg.data for m in rec.messages(["/follow/state"])]
        targets = {m.msg.header.stamp.sec * 10**9 + m.msg.header.stamp.nanosec: (m.msg.point.x, m.msg.point.y)
                   for m in rec.messages(["/follow/target"])}
    assert [r["state"] for r in rows] == states
    located = [r for r in rows if r["x"]]
    assert len(located) > 0.8 * len(rows) and {int(r["stamp_ns"]) for r in located} == set(targets)
    err = [np.hypot(float(r["x"]) - targets[int(r["stamp_ns"])][0], float(r["y"]) - targets[int(r["stamp_ns"])][1])
           for r in located]
    assert max(err) < 0.02


def test_replay_from_a_given_box_and_the_bad_options(rgbd_run, tmp_path):
    bag, _ = rgbd_run
    out = tmp_path / "t.csv"
    res = runner.invoke(app, ["follow", "replay", str(bag), "--sensor", "rgbd", "--init-box", "280,100,80,300",
                              "--out", str(out), "--odom-topic", "/odom"])
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(open(out)))
    assert rows[0]["state"] == "follow" and rows[0]["x"]
    with pytest.warns(UserWarning, match="taken as static"):  # the bag has odometry, and it was not given
        res = runner.invoke(app, ["follow", "replay", str(bag), "--sensor", "rgbd", "--out", str(out)])
    assert res.exit_code == 0 and "static robot" in res.output
    for args, why in ((["--init-box", "1,2,3"], "--init-box takes 4"),
                      (["--camera-mount", "a,b"], "--camera-mount takes 6"),
                      (["--model", "torso"], "lidar path's"),
                      (["--color-topic", "/nope"], "/nope"),
                      (["--person", "anna"], "give the gallery too"),
                      (["--odom-topic", "/odom", "--fixed-frame", "odom"], "not both")):
        res = runner.invoke(app, ["follow", "replay", str(bag), "--sensor", "rgbd", "--out", str(tmp_path / "x.csv"),
                                  *args])
        assert res.exit_code == 2 and why in res.output, (args, res.output)
    res = runner.invoke(app, ["follow", "replay", str(bag), "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 2 and "--model is required" in res.output
    res = runner.invoke(app, ["follow", "replay", str(bag), "--model", "torso", "--init-box", "1,2,3,4",
                              "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 2 and "for --sensor rgbd" in res.output
    assert not (tmp_path / "x.csv").exists()


def test_a_recording_without_camera_info_or_mount_is_a_clear_error(tmp_path):
    """Colour and depth but no CameraInfo → the error names it; with CameraInfo but no TF → it asks for the mount."""
    from pomona.io import to_ros
    from pomona.io.writer import BagWriter

    bag = tmp_path / "b.mcap"
    with BagWriter(bag) as w:
        w.add_topic("/camera/color/image_raw", "sensor_msgs/msg/Image")
        w.add_topic("/camera/depth/image_raw", "sensor_msgs/msg/Image")
        w.write("/camera/color/image_raw", 1, to_ros.image_msg(Image(1, "cam", RGB, "rgb8")))
        w.write("/camera/depth/image_raw", 1, to_ros.image_msg(Image(1, "cam", DEPTH, "32FC1")))
    res = runner.invoke(app, ["follow", "replay", str(bag), "--sensor", "rgbd", "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 2 and "CameraInfo" in res.output, res.output
    bag2 = tmp_path / "c.mcap"
    K = np.array([[5.0, 0, 2.5], [0, 5, 1.5], [0, 0, 1]])
    with BagWriter(bag2) as w:
        w.add_topic("/camera/color/image_raw", "sensor_msgs/msg/Image")
        w.add_topic("/camera/depth/image_raw", "sensor_msgs/msg/Image")
        w.add_topic("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo")
        w.write("/camera/color/camera_info", 1, to_ros.camera_info_msg(1, "cam", 6, 4, K))
        w.write("/camera/color/image_raw", 1, to_ros.image_msg(Image(1, "cam", RGB, "rgb8")))
        w.write("/camera/depth/image_raw", 1, to_ros.image_msg(Image(1, "cam", DEPTH, "32FC1")))
    res = runner.invoke(app, ["follow", "replay", str(bag2), "--sensor", "rgbd", "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 2 and "--camera-mount" in res.output, res.output
    res = runner.invoke(app, ["follow", "replay", str(bag2), "--sensor", "rgbd", "--camera-mount", "0.5,0,1,0,0,0",
                              "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 0, res.output
    assert "1 rows from 1 frames" in res.output


def test_a_misaligned_pair_is_skipped_with_a_warning_and_the_replay_goes_on(tmp_path):
    """As the live node drops it: the first frame's depth has another size, the second frame is fine."""
    from pomona.io import to_ros
    from pomona.io.writer import BagWriter

    bag = tmp_path / "m.mcap"
    K = np.array([[5.0, 0, 2.5], [0, 5, 1.5], [0, 0, 1]])
    with BagWriter(bag) as w:
        for topic, kind in (("/camera/color/image_raw", "sensor_msgs/msg/Image"),
                            ("/camera/depth/image_raw", "sensor_msgs/msg/Image"),
                            ("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo")):
            w.add_topic(topic, kind)
        w.write("/camera/color/camera_info", 1, to_ros.camera_info_msg(1, "cam", 6, 4, K))
        for t, depth in ((MS, np.ones((2, 3), np.float32)), (70 * MS, DEPTH)):
            w.write("/camera/color/image_raw", t, to_ros.image_msg(Image(t, "cam", RGB, "rgb8")))
            w.write("/camera/depth/image_raw", t, to_ros.image_msg(Image(t, "cam", depth, "32FC1")))
    with pytest.warns(UserWarning, match="not aligned to colour"):
        res = runner.invoke(app, ["follow", "replay", str(bag), "--sensor", "rgbd", "--camera-mount", "0.5,0,1,0,0,0",
                                  "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 0, res.output
    assert "1 rows from 1 frames" in res.output and "2 unpaired images" in res.output
