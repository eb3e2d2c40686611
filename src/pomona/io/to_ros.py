"""Pomona types → rosbags message objects (ROS 2), for writing bags.

The inverse of :mod:`pomona.io.convert`. Every function takes the shared
typestore's classes, so the messages serialise with the definitions embedded
in Pomona's bags.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from pomona.io.typestore import get_typestore
from pomona.types import Image, Imu, LaserScan, Odometry, Pose3D, Transform


def _t():
    return get_typestore().types


def time_msg(stamp_ns: int):
    """``builtin_interfaces/Time`` of an integer-nanosecond stamp."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return _t()["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)


def header_msg(stamp_ns: int, frame_id: str):
    """``std_msgs/Header``."""
    return _t()["std_msgs/msg/Header"](stamp=time_msg(stamp_ns), frame_id=frame_id)


def point_msg(p) -> object:
    """``geometry_msgs/Point`` from a 3-vector."""
    return _t()["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2]))


def vector3_msg(v) -> object:
    """``geometry_msgs/Vector3`` from a 3-vector."""
    return _t()["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def twist_msg(v: float, w: float) -> object:
    """``geometry_msgs/Twist`` of a planar command: ``v`` forward (m/s), ``w`` about z (rad/s)."""
    return _t()["geometry_msgs/msg/Twist"](linear=vector3_msg([v, 0.0, 0.0]), angular=vector3_msg([0.0, 0.0, w]))


def quaternion_msg(q) -> object:
    """``geometry_msgs/Quaternion`` from ``(x, y, z, w)``."""
    return _t()["geometry_msgs/msg/Quaternion"](x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def pose_msg(pose: Pose3D):
    """``geometry_msgs/Pose``."""
    return _t()["geometry_msgs/msg/Pose"](position=point_msg(pose.position), orientation=quaternion_msg(pose.quaternion))


def laserscan_msg(scan: LaserScan):
    """``sensor_msgs/LaserScan`` of a :class:`LaserScan`."""
    intens = scan.intensities if scan.intensities is not None else np.zeros(0, np.float32)
    return _t()["sensor_msgs/msg/LaserScan"](
        header=header_msg(scan.stamp_ns, scan.frame_id),
        angle_min=float(scan.angle_min),
        angle_max=float(scan.angle_max),
        angle_increment=float(scan.angle_increment),
        time_increment=float(scan.time_increment),
        scan_time=float(scan.scan_time),
        range_min=float(scan.range_min),
        range_max=float(scan.range_max),
        ranges=np.ascontiguousarray(scan.ranges, dtype=np.float32),
        intensities=np.ascontiguousarray(intens, dtype=np.float32),
    )


@lru_cache(maxsize=64)
def _cov_cached(diag: tuple[float, ...], n: int) -> np.ndarray:
    cov = np.zeros((n, n))
    cov[np.diag_indices(n)] = diag
    cov = cov.reshape(-1)
    cov.setflags(write=False)
    return cov


def _cov(diag: tuple[float, ...], n: int) -> np.ndarray:
    """Row-major n×n covariance with ``diag`` on the diagonal (cached: the same few are written at 200 Hz)."""
    return _cov_cached(tuple(float(d) for d in diag), n)


def odometry_msg(odom: Odometry, pose_var: tuple[float, ...] = (1e-3,) * 6, twist_var: tuple[float, ...] = (1e-3,) * 6):
    """``nav_msgs/Odometry`` with diagonal covariances."""
    t = _t()
    return t["nav_msgs/msg/Odometry"](
        header=header_msg(odom.stamp_ns, odom.frame_id),
        child_frame_id=odom.child_frame_id,
        pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose_msg(odom.pose), covariance=_cov(pose_var, 6)),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](linear=vector3_msg(odom.linear_velocity), angular=vector3_msg(odom.angular_velocity)),
            covariance=_cov(twist_var, 6),
        ),
    )


def imu_msg(imu: Imu, gyro_var: float = 1e-4, accel_var: float = 1e-2, orient_var: float = 1e-3):
    """``sensor_msgs/Imu`` with diagonal covariances."""
    return _t()["sensor_msgs/msg/Imu"](
        header=header_msg(imu.stamp_ns, imu.frame_id),
        orientation=quaternion_msg(imu.orientation),
        orientation_covariance=_cov((orient_var,) * 3, 3),
        angular_velocity=vector3_msg(imu.angular_velocity),
        angular_velocity_covariance=_cov((gyro_var,) * 3, 3),
        linear_acceleration=vector3_msg(imu.linear_acceleration),
        linear_acceleration_covariance=_cov((accel_var,) * 3, 3),
    )


def transform_stamped_msg(tf: Transform):
    """``geometry_msgs/TransformStamped``."""
    t = _t()
    return t["geometry_msgs/msg/TransformStamped"](
        header=header_msg(tf.stamp_ns, tf.parent_frame),
        child_frame_id=tf.child_frame,
        transform=t["geometry_msgs/msg/Transform"](
            translation=vector3_msg(tf.pose.position), rotation=quaternion_msg(tf.pose.quaternion)
        ),
    )


def tf_message(transforms: list[Transform]):
    """``tf2_msgs/TFMessage`` holding ``transforms``."""
    return _t()["tf2_msgs/msg/TFMessage"](transforms=[transform_stamped_msg(tf) for tf in transforms])


def pose_stamped_msg(stamp_ns: int, frame_id: str, pose: Pose3D):
    """``geometry_msgs/PoseStamped``."""
    return _t()["geometry_msgs/msg/PoseStamped"](header=header_msg(stamp_ns, frame_id), pose=pose_msg(pose))


def image_msg(img: Image):
    """``sensor_msgs/Image`` of an :class:`Image` (little-endian, rows packed without padding)."""
    from pomona.io.images import encoding_layout

    dtype, channels = encoding_layout(img.encoding)  # the reader's table: what is written reads back
    data = np.ascontiguousarray(img.data, dtype=np.dtype(dtype).newbyteorder("<"))
    height, width = data.shape[:2]
    if (data.shape[2] if data.ndim == 3 else 1) != channels:
        raise ValueError(f"{img.encoding} needs {channels} channel(s), got shape {data.shape}")
    return _t()["sensor_msgs/msg/Image"](
        header=header_msg(img.stamp_ns, img.frame_id), height=height, width=width, encoding=img.encoding,
        is_bigendian=0, step=width * channels * data.itemsize, data=data.view(np.uint8).reshape(-1),
    )


def camera_info_msg(stamp_ns: int, frame_id: str, width: int, height: int, K: np.ndarray):
    """``sensor_msgs/CameraInfo`` of an undistorted pinhole camera with matrix ``K``."""
    t = _t()
    P = np.zeros((3, 4))
    P[:, :3] = K
    return t["sensor_msgs/msg/CameraInfo"](
        header=header_msg(stamp_ns, frame_id), height=height, width=width, distortion_model="plumb_bob",
        d=np.zeros(5), k=np.asarray(K, float).reshape(-1), r=np.eye(3).reshape(-1), p=P.reshape(-1),
        binning_x=0, binning_y=0,
        roi=t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )


def pointcloud2_msg(stamp_ns: int, frame_id: str, xyz: np.ndarray, intensity: np.ndarray | None = None):
    """``sensor_msgs/PointCloud2`` (unorganised, little-endian float32 ``x, y, z`` [+ ``intensity``]) of ``(N, 3)`` points."""
    t = _t()
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    names = ["x", "y", "z"] + (["intensity"] if intensity is not None else [])
    rec = np.empty(xyz.shape[0], dtype=[(n, "<f4") for n in names])
    rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    if intensity is not None:
        rec["intensity"] = np.asarray(intensity, dtype=np.float32).reshape(-1)
    fields = [t["sensor_msgs/msg/PointField"](name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate(names)]
    step = 4 * len(names)
    return t["sensor_msgs/msg/PointCloud2"](
        header=header_msg(stamp_ns, frame_id), height=1, width=int(xyz.shape[0]), fields=fields, is_bigendian=False,
        point_step=step, row_step=step * int(xyz.shape[0]), data=rec.view(np.uint8).reshape(-1).copy(), is_dense=True)
