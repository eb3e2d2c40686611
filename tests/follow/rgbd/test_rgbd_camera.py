"""The RGB-D camera model: pinhole projection and mount against OpenCV and the simulator, loading, CameraInfo."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pomona.errors import ConfigError, InputError
from pomona.follow.rgbd.camera import R_LINK_OPTICAL, CameraModel, CameraModelConfig, load_camera

MOUNT = dict(xyz=(0.55, -0.1, 0.95), rpy_deg=(3.0, 12.0, -7.0))  # a slightly rolled, pitched-down, yawed camera


def cam(**kw) -> CameraModel:
    return CameraModel(CameraModelConfig(**kw))


def random_points(n: int = 200, seed: int = 0) -> np.ndarray:
    """Points in front of a forward-looking camera at ~1 m height (base_link)."""
    rng = np.random.default_rng(seed)
    return np.column_stack((rng.uniform(2.0, 8.0, n), rng.uniform(-1.5, 1.5, n), rng.uniform(0.2, 1.8, n)))


def test_builtin_realsense_d435():
    c = load_camera("realsense_d435")
    assert (c.width, c.height) == (640, 480)
    np.testing.assert_array_equal(c.K, [[615.0, 0, 319.5], [0, 615.0, 239.5], [0, 0, 1]])
    np.testing.assert_array_equal(c.t, [0.6, 0.0, 1.0])
    # 42° vertical field of view of the D435 colour sensor within 1°: 2·atan(240/615) = 42.6°
    assert np.degrees(2 * np.arctan(240 / c.K[1, 1])) == pytest.approx(42.0, abs=1.0)


def test_overrides_and_frozen_config():
    c = load_camera("realsense_d435", ["fx=600", "xyz=[0.5, 0, 1.2]"])
    assert c.K[0, 0] == 600.0 and c.t[2] == 1.2
    with pytest.raises(Exception):
        c.config.fx = 1.0  # frozen: the cached K cannot go stale
    with pytest.raises(ValueError):
        c.K[0, 0] = 1.0  # read-only


def test_link_optical_constant_and_rotation_agree_with_the_simulator():
    from pomona.sim import camera as simcam

    np.testing.assert_array_equal(R_LINK_OPTICAL, simcam.R_LINK_OPTICAL)
    for rpy in [(0, 0, 0), (0, 0, 90), MOUNT["rpy_deg"], (-20.0, 35.0, 170.0)]:
        sim = simcam.CameraConfig(rpy_deg=rpy)
        np.testing.assert_allclose(cam(rpy_deg=rpy).R, simcam.optical_rotation(sim), atol=1e-12)


def test_projection_agrees_with_the_simulator():
    from pomona.sim.camera import CameraConfig, deproject, intrinsics, optical_rotation, project

    sim = CameraConfig(width=320, height=240, fovy_deg=58.0, **MOUNT)
    K = intrinsics(sim)
    c = CameraModel.from_K(K, 320, 240, **MOUNT)
    pts = random_points()
    p_opt = (pts - np.array(MOUNT["xyz"])) @ optical_rotation(sim)
    uv, z = c.base_to_pixel(pts)
    np.testing.assert_allclose(uv, project(K, p_opt), atol=1e-9)
    np.testing.assert_allclose(z, p_opt[:, 2], atol=1e-12)
    np.testing.assert_allclose(c.pixel_to_optical(uv, z), deproject(K, uv, z), atol=1e-9)


def test_projection_agrees_with_opencv():
    cv2 = pytest.importorskip("cv2")
    c = cam(fx=610.0, fy=612.0, cx=318.2, cy=243.9, **MOUNT)
    pts = random_points(seed=1)
    r_cb = c.R.T  # base → optical: p_o = R^T (p_b − t)
    rvec, _ = cv2.Rodrigues(r_cb)
    tvec = -r_cb @ c.t
    ref, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), rvec, tvec, c.K, None)
    uv, z = c.base_to_pixel(pts)
    assert np.all(z > 0)
    np.testing.assert_allclose(uv, ref.reshape(-1, 2), atol=1e-6)


def test_round_trip_pixel_base_pixel():
    c = cam(**MOUNT)
    rng = np.random.default_rng(2)
    uv = np.column_stack((rng.uniform(0, 639, 300), rng.uniform(0, 479, 300)))
    z = rng.uniform(0.3, 10.0, 300)
    uv2, z2 = c.base_to_pixel(c.pixel_to_base(uv, z))
    np.testing.assert_allclose(uv2, uv, atol=1e-9)
    np.testing.assert_allclose(z2, z, atol=1e-12)


def test_point_straight_ahead_projects_to_the_principal_point():
    c = cam(cx=321.0, cy=238.0)  # mounted at (0.6, 0, 1.0) looking ahead
    uv, z = c.base_to_pixel([[4.0, 0.0, 1.0]])
    np.testing.assert_allclose(uv[0], [321.0, 238.0], atol=1e-12)
    assert z[0] == pytest.approx(3.4)
    # a point 0.5 m to the left and 0.2 m up at 2 m depth: left is −u, up is −v
    uv, _ = c.base_to_pixel([[2.6, 0.5, 1.2]])
    np.testing.assert_allclose(uv[0], [321.0 - 615 * 0.25, 238.0 - 615 * 0.1], atol=1e-9)


def test_yaw_and_pitch_move_the_image_as_expected():
    yaw = cam(rpy_deg=(0.0, 0.0, 10.0))  # turned 10° to the left
    d = 3.0
    uv, _ = yaw.base_to_pixel([[0.6 + d * np.cos(np.radians(10)), d * np.sin(np.radians(10)), 1.0]])
    np.testing.assert_allclose(uv[0], [319.5, 239.5], atol=1e-9)  # along the new axis: the centre
    uv, _ = yaw.base_to_pixel([[0.6 + d, 0.0, 1.0]])  # straight ahead now appears right of the centre
    np.testing.assert_allclose(uv[0], [319.5 + 615 * np.tan(np.radians(10)), 239.5], atol=1e-9)
    pitch = cam(rpy_deg=(0.0, 20.0, 0.0))  # positive pitch: nose down (REP 103)
    uv, _ = pitch.base_to_pixel([[0.6 + d, 0.0, 1.0]])  # a point at camera height appears above the centre
    np.testing.assert_allclose(uv[0], [319.5, 239.5 - 615 * np.tan(np.radians(20))], atol=1e-9)
    left = cam(rpy_deg=(0.0, 0.0, 90.0))
    uv, z = left.base_to_pixel([[0.6, -2.0, 1.0], [0.6, 2.0, 1.0]])
    assert np.isnan(uv[0]).all() and z[0] == pytest.approx(-2.0)  # behind the camera: no pixel
    np.testing.assert_allclose(uv[1], [319.5, 239.5], atol=1e-9)


def test_depth_to_base_of_a_flat_depth_image():
    c = cam(width=64, height=48, fx=60.0, fy=60.0, cx=31.5, cy=23.5)
    depth = np.full((48, 64), 2.0, np.float32)
    depth[10, 20] = 0.0
    depth[11, 21] = np.nan
    pts = c.depth_to_base(depth)
    assert pts.shape == (48, 64, 3)
    v, u = 30, 5
    np.testing.assert_allclose(pts[v, u], [0.6 + 2.0, -(u - 31.5) / 60 * 2.0, 1.0 - (v - 23.5) / 60 * 2.0], atol=1e-12)
    assert np.isnan(pts[10, 20]).all() and np.isnan(pts[11, 21]).all()
    assert np.count_nonzero(np.isnan(pts[..., 0])) == 2
    rows, cols = np.array([0, 7, 47]), np.array([3, 63])
    np.testing.assert_array_equal(c.depth_to_base(depth, rows, cols), pts[np.ix_(rows, cols)])
    # the whole-image deprojection equals the per-pixel one
    vv, uu = np.mgrid[0:48, 0:64]
    ref = c.pixel_to_base(np.column_stack((uu.ravel(), vv.ravel())), depth.ravel().astype(float))
    ok = np.isfinite(depth.ravel()) & (depth.ravel() > 0)
    np.testing.assert_allclose(pts.reshape(-1, 3)[ok], ref[ok], atol=1e-12)
    with pytest.raises(InputError, match="does not match"):
        c.depth_to_base(np.zeros((48, 63), np.float32))


def _camera_info_ros2(k, d, model="plumb_bob", width=640, height=480):
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="cam")
    roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return T["sensor_msgs/msg/CameraInfo"](
        header=header, height=height, width=width, distortion_model=model, d=np.asarray(d, float),
        k=np.asarray(k, float), r=np.eye(3).ravel(), p=np.zeros(12), binning_x=0, binning_y=0, roi=roi)


K_INFO = [612.3, 0.0, 322.1, 0.0, 611.8, 241.7, 0.0, 0.0, 1.0]


def test_from_camera_info_ros2_and_ros1():
    pytest.importorskip("rosbags")
    c = CameraModel.from_camera_info(_camera_info_ros2(K_INFO, [0.0] * 5), xyz=(0.6, 0, 1.0))
    np.testing.assert_allclose(c.K.ravel(), K_INFO)
    assert (c.width, c.height) == (640, 480) and c.t[0] == 0.6
    ros1 = SimpleNamespace(K=K_INFO, D=[], width=1280, height=720, distortion_model="")
    c1 = CameraModel.from_camera_info(ros1)
    assert c1.width == 1280 and c1.K[1, 2] == pytest.approx(241.7)


def test_from_camera_info_rejects_distortion_and_bad_k():
    pytest.importorskip("rosbags")
    with pytest.raises(InputError, match="does not undistort"):
        CameraModel.from_camera_info(_camera_info_ros2(K_INFO, [0.1, -0.05, 0, 0, 0]))
    with pytest.raises(InputError, match="uncalibrated"):
        CameraModel.from_camera_info(_camera_info_ros2([0.0] * 9, []))
    with pytest.raises(InputError, match="not a sensor_msgs/CameraInfo"):
        CameraModel.from_camera_info(SimpleNamespace(width=1))
    with pytest.raises(InputError, match="outside"):  # principal point beyond a 320-wide image
        CameraModel.from_camera_info(_camera_info_ros2(K_INFO, [], width=320, height=240))


def test_from_K_rejects_skew_and_bad_shapes():
    K = np.array([[600.0, 2.0, 320.0], [0, 600.0, 240.0], [0, 0, 1]])
    with pytest.raises(InputError, match="no skew"):
        CameraModel.from_K(K, 640, 480)
    with pytest.raises(InputError, match="3×3"):
        CameraModel.from_K(np.eye(4), 640, 480)
    with pytest.raises(InputError, match="fx"):
        CameraModel.from_K(np.diag([-1.0, 600.0, 1.0]), 640, 480)


def test_yaml_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nfx: 600\nfocal: 3\n")
    with pytest.raises(ConfigError, match="focal: unknown key"):
        load_camera(bad)
    bad.write_text("name: x\nfx: -600\n")
    with pytest.raises(ConfigError, match="fx"):
        load_camera(bad)
    bad.write_text("name: x\nwidth: 320\ncx: 400\n")
    with pytest.raises(ConfigError, match="principal point"):
        load_camera(bad)
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="invalid YAML"):
        load_camera(bad)
    with pytest.raises(ConfigError, match="not found"):
        load_camera(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="unknown camera 'kinect'"):
        load_camera("kinect")
    with pytest.raises(ConfigError, match="unknown camera 'rplidar_s2'"):
        load_camera("rplidar_s2")  # a lidar profile is not a camera (cameras live in configs/cameras)
    from pomona.config import builtin_dir

    with pytest.raises(ConfigError, match="unknown key"):
        load_camera(builtin_dir("sensors") / "rplidar_s2.yaml")
