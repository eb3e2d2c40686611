"""Run a scenario and record it as a ROS 2 MCAP bag with ground truth.

Topics (all stamps integer ns from ``scenario.start_time_s``):

==================  ==============================  ==========================================
topic               type                            content
==================  ==============================  ==========================================
``/scan``           sensor_msgs/msg/LaserScan       the lidar, frame ``laser``; header stamp =
                                                    first beam, log time = last beam
``/odom``           nav_msgs/msg/Odometry           wheel odometry, ``odom`` → ``base_link``
``/imu``            sensor_msgs/msg/Imu             IMU in ``base_link``
``/tf``             tf2_msgs/msg/TFMessage          ``odom`` → ``base_link`` (from odometry)
``/tf_static``      tf2_msgs/msg/TFMessage          ``base_link`` → ``laser`` (latched, once)
``/truth/pose``     geometry_msgs/msg/PoseStamped   true ``base_link`` pose in ``map``
``/truth/beams``    pomona_msgs/msg/BeamTruth       per beam: geom, class, object, true range
``/truth/people``   pomona_msgs/msg/PeopleTruth     walkers: torso centre in ``laser`` and ``map``
``/truth/world``    pomona_msgs/msg/WorldTruth      trees (row, index, x, y, r) and objects, once
``/ins``            nav_msgs/msg/Odometry           with ``ins:`` only: GPS/INS ``map`` → ``base_link``
                                                    (:mod:`pomona.sim.ins`: noise, drift, jumps)
==================  ==============================  ==========================================

With ``rolling:`` (a servo rolling the lidar about x, seed 004; :mod:`pomona.sim.rolling`)
each chunk of a scan is cast from the rolled laser pose at its time, and there are
also (default names, see :class:`~pomona.sim.scenario.RollingConfig`):

=======================  ==================================  =====================================
topic                    type                                content
=======================  ==================================  =====================================
``/servo``               sensor_msgs/msg/JointState          the encoder: name ``[lidar_roll]``,
                                                             position ``[θ measured, rad]``; stamp
                                                             and log time = the encoder's stamp
``/wheels``              sensor_msgs/msg/JointState          at the odometry rate: velocity of
                                                             ``front_left, rear_left, front_right,
                                                             rear_right`` (rad/s)
``/truth/servo``         sensor_msgs/msg/JointState          true θ (rad) and dθ/dt (rad/s) at the
                                                             true sample times
``/truth/extrinsics``    geometry_msgs/msg/TransformStamped  latched: ``laser_mount_rolled`` →
                                                             ``laser`` (``R_c``, ``t_c``)
=======================  ==================================  =====================================

and ``/tf_static`` also holds ``base_link`` → ``laser_mount`` (``lidar.xyz``, identity).

Same scenario, seed and duration → the same bytes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pomona.geometry import matrix_to_quat, quat_from_euler, quat_to_matrix
from pomona.io import to_ros
from pomona.io.typestore import get_typestore
from pomona.io.writer import BagWriter
from pomona.sensors import load_lidar_profile
from pomona.sim import labels
from pomona.sim import rolling as roll
from pomona.sim.camera_stream import CameraStream
from pomona.sim.ins import InsStream
from pomona.sim.lidar import LidarSim, RawScan
from pomona.sim.motion import Motion
from pomona.sim.scenario import RollingConfig, Scenario
from pomona.sim.world import World, build_world
from pomona.types import Imu, LaserScan, Odometry, Pose3D, Transform

Controller = Callable[[LaserScan, float], tuple[float, float]]

TOPICS = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/imu": "sensor_msgs/msg/Imu",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/truth/pose": "geometry_msgs/msg/PoseStamped",
    "/truth/beams": "pomona_msgs/msg/BeamTruth",
    "/truth/people": "pomona_msgs/msg/PeopleTruth",
    "/truth/world": "pomona_msgs/msg/WorldTruth",
}
LATCHED = {"/tf_static", "/truth/world"}
#: Extra topics of a rolling-lidar run (``scenario.rolling`` set), under their default names.
ROLLING_TOPICS = {
    "/servo": "sensor_msgs/msg/JointState",
    "/wheels": "sensor_msgs/msg/JointState",
    "/truth/servo": "sensor_msgs/msg/JointState",
    "/truth/extrinsics": "geometry_msgs/msg/TransformStamped",
}
ROLLING_LATCHED = {"/truth/extrinsics"}


def rolling_topics(cfg: RollingConfig) -> dict[str, tuple[str, bool]]:
    """``{topic: (msgtype, latched)}`` of a rolling-lidar run under ``cfg``'s topic names."""
    names = (cfg.servo_topic, cfg.wheels_topic, cfg.truth_servo_topic, cfg.truth_extrinsics_topic)
    out = {name: (msgtype, default in ROLLING_LATCHED) for name, (default, msgtype) in zip(names, ROLLING_TOPICS.items())}
    if len(out) != len(ROLLING_TOPICS):
        from pomona.errors import ConfigError

        raise ConfigError(f"rolling topic names must differ: {', '.join(names)}")
    return out


@dataclass
class SimSummary:
    """What a run produced: counts per topic and per beam class, the world's contents."""

    path: Path | None
    scenario: str
    seed: int
    duration: float
    scans: int
    beams_per_scan: int
    counts: dict[str, int] = field(default_factory=dict)
    class_counts: dict[str, int] = field(default_factory=dict)
    walkers: int = 0
    trees: int = 0
    objects: int = 0


def _ns(scn: Scenario, t: float) -> int:
    return int(scn.start_time_s) * 1_000_000_000 + int(round(t * 1e9))


def _mount(scn: Scenario) -> tuple[np.ndarray, np.ndarray]:
    r, p, y = np.radians(scn.lidar.rpy_deg)
    return np.asarray(scn.lidar.xyz, float), quat_to_matrix(quat_from_euler(r, p, y))


class Simulation:
    """A scenario ready to run: world, lidar, robot trajectory; :meth:`scans` yields scans with truth."""

    def __init__(self, scn: Scenario, seed: int, duration: float | None = None, threads: int = 1) -> None:
        self.scn = scn
        self.seed = int(seed)
        self.duration = float(duration if duration is not None else scn.duration)
        if not self.duration > 0:
            from pomona.errors import ConfigError

            raise ConfigError(f"duration must be positive, got {self.duration:g} s")
        ss = np.random.SeedSequence(self.seed)
        world_ss, motion_ss, lidar_ss = ss.spawn(3)
        self.ins_seed = ss.spawn(1)[0]  # spawned after the others, so adding an INS changes no other stream
        self.rolling_seed = ss.spawn(1)[0]  # likewise for a rolling lidar (encoder jitter, wheel noise)
        self.world: World = build_world(scn, np.random.default_rng(world_ss))
        self.profile = load_lidar_profile(scn.lidar.profile, scn.lidar.set)
        self.lidar = LidarSim(self.profile, scn.lidar.chunks, np.random.default_rng(lidar_ss), threads=threads)
        self.traj = Motion(scn, self.world, motion_ss)
        if scn.robot.mode != "external":  # scripted drivers: the whole run can be integrated up front
            self.traj.advance_to(self.duration + self.lidar.scan_duration + 2.0 / scn.imu_rate_hz)
        self.mount_t, self.mount_r = _mount(scn)
        self.servo: roll.ServoProfile | None = None
        self.encoder: roll.EncoderSamples | None = None
        if scn.rolling is not None:
            enc_ss, wheel_ss = self.rolling_seed.spawn(2)
            self.servo = roll.ServoProfile(scn.rolling)
            self.extrinsic_r, self.extrinsic_t = roll.extrinsics(scn.rolling)
            self.encoder = roll.encoder_samples(scn.rolling, self.servo, self.duration, np.random.default_rng(enc_ss))
            self.wheel_rng = np.random.default_rng(wheel_ss)
        period = 1.0 / self.profile.rate_hz
        n = int(np.floor((self.duration - self.lidar.scan_duration) / period + 1e-9)) + 1
        self.scan_times = np.arange(max(n, 0)) * period
        if n < 1:
            from pomona.errors import ConfigError

            raise ConfigError(f"duration {self.duration:g} s is shorter than one {self.profile.name} scan "
                              f"({self.lidar.scan_duration:.3f} s)")

    def sensor_pose(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sensor position(s) and rotation(s) in the world at time(s) ``t``.

        A rolling lidar (:mod:`pomona.sim.rolling`): ``laser`` in ``base_link`` is
        ``lidar.xyz + R_x(θ(t)) t_c`` with the rotation ``R_x(θ(t)) R_c``.
        """
        pos, rot = self.traj.pose_at(t)
        if self.servo is None:
            return pos + rot @ self.mount_t, rot @ self.mount_r
        lt, lr = roll.laser_in_mount(self.servo.angle(np.atleast_1d(np.asarray(t, float))), self.extrinsic_r,
                                     self.extrinsic_t)
        return pos + np.einsum("nij,nj->ni", rot, self.mount_t + lt), rot @ lr

    def cast_scan(self, t0: float) -> RawScan:
        """Cast the scan whose first beam is at ``t0`` (s)."""
        times = self.lidar.chunk_times(t0)
        spos, srot = self.sensor_pose(times)
        bpos, brot = self.traj.pose_at(times)
        w = self.world
        mpos, mquat = w.mocap_at(times, bpos, matrix_to_quat(brot))

        def pose_chunk(c: int):
            w.apply_mocap(mpos[c], mquat[c])
            return spos[c], srot[c]

        return self.lidar.cast(w, pose_chunk, w.robot_body)

    def laser_scan(self, raw: RawScan, t0: float) -> LaserScan:
        """The :class:`LaserScan` a driver would publish for the scan cast at ``t0`` (stamp: its first beam)."""
        p = self.profile
        return LaserScan(raw.ranges, p.angle_min, p.angle_increment, p.range_min, p.range_max, stamp_ns=_ns(self.scn, t0),
                         frame_id=self.scn.lidar.frame_id, intensities=raw.intensities, scan_time=p.scan_time,
                         time_increment=p.time_increment)

    def pose_world(self, t: float) -> None:
        """Pose walkers and robot at time ``t`` (s), e.g. before rendering a camera."""
        bpos, brot = self.traj.pose_at(np.array([t]))
        self.world.pose_at(t, bpos[0], matrix_to_quat(brot[0]))

    def people_truth(self, t0: float, raw: RawScan) -> list[dict]:
        """Each present walker's torso centre in the sensor frame at the time the lidar swept past it.

        The sweep time is that of the beam pointing at the walker at ``t0``; the
        sensor pose at those times is interpolated once for all walkers.
        """
        walkers = [w for w in self.world.walkers if bool(w.script.present(t0))]
        if not walkers:
            return []
        spos0, srot0 = self.sensor_pose(np.array([t0]))
        xy0 = np.array([w.script.position(t0) for w in walkers])
        rel = (np.column_stack((xy0, np.full(len(walkers), spos0[0][2]))) - spos0[0]) @ srot0[0]
        bearing = np.arctan2(rel[:, 1], rel[:, 0])
        p = self.profile
        beam = np.clip(np.round((bearing - p.angle_min) / p.angle_increment), 0, p.n_beams - 1)
        tb = t0 + beam * p.time_increment
        sp, sr = self.sensor_pose(tb)
        person = raw.label == labels.PERSON
        out = []
        for k, wm in enumerate(walkers):
            script = wm.script
            xy = script.position(tb[k])
            z = float(self.world.terrain.height(xy[0], xy[1])) + wm.body.torso_z[0]
            centre_map = np.array([xy[0], xy[1], z])
            vel = script.velocity(tb[k])
            out.append(dict(
                id=wm.id, centre_laser=sr[k].T @ (centre_map - sp[k]), centre_map=centre_map,
                yaw=float(script.heading(tb[k])[0]), half_width=wm.body.torso_half_width,
                half_depth=wm.body.torso_half_depth, velocity=np.array([vel[0], vel[1], 0.0]),
                beams_on_torso=int(np.count_nonzero(raw.geom_id == wm.torso_geom)),
                beams_on_body=int(np.count_nonzero(person & (raw.object_id == wm.id))),
            ))
        return out


def world_msg(sim: Simulation, stamp: int):
    """The latched ``/truth/world`` message: trees and objects of the run."""
    t = get_typestore().types
    trees = [t["pomona_msgs/msg/TreeTruth"](
        id=tr.id, row=tr.row, index=tr.index, x=tr.x, y=tr.y, z=float(sim.world.terrain.height(tr.x, tr.y)),
        trunk_radius=tr.trunk_radius, trunk_height=tr.trunk_height, crown_radius=tr.crown_radius)
        for tr in sim.world.trees]
    objects = []
    for part in sim.world.statics:
        pose = Pose3D(np.asarray(part.centre), quat_from_euler(0, 0, part.yaw))
        objects.append(t["pomona_msgs/msg/ObjectTruth"](
            id=part.object_id, kind=part.kind, label=part.label, pose=to_ros.pose_msg(pose),
            size=to_ros.vector3_msg(2 * np.asarray(part.half))))
    return t["pomona_msgs/msg/WorldTruth"](header=to_ros.header_msg(stamp, "map"), scenario=sim.scn.name,
                                           seed=sim.seed % (2 ** 32), trees=trees, objects=objects)


def _beams_msg(raw: RawScan, stamp: int, frame: str):
    return get_typestore().types["pomona_msgs/msg/BeamTruth"](
        header=to_ros.header_msg(stamp, frame), geom_id=raw.geom_id, label=raw.label, object_id=raw.object_id,
        true_range=raw.true_range, flags=raw.flags)


def people_msg(people: list[dict], stamp: int, frame: str):
    """A ``/truth/people`` message from :meth:`Simulation.people_truth` rows."""
    t = get_typestore().types
    msgs = [t["pomona_msgs/msg/PersonTruth"](
        id=p["id"], torso_center=to_ros.point_msg(p["centre_laser"]), torso_center_map=to_ros.point_msg(p["centre_map"]),
        yaw_map=p["yaw"], torso_half_width=p["half_width"], torso_half_depth=p["half_depth"],
        velocity_map=to_ros.vector3_msg(p["velocity"]), beams_on_torso=p["beams_on_torso"],
        beams_on_body=p["beams_on_body"]) for p in people]
    return t["pomona_msgs/msg/PeopleTruth"](header=to_ros.header_msg(stamp, frame), people=msgs)


def simulate(
    scn: Scenario,
    seed: int,
    out: str | Path,
    *,
    duration: float | None = None,
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
    controller: Controller | None = None,
    threads: int | None = None,
) -> SimSummary:
    """Run ``scn`` with ``seed`` for ``duration`` seconds and write the bag to ``out`` (``.mcap``).

    ``controller(scan, t)`` is called with every :class:`LaserScan` as it arrives
    (``t`` in s since the start) and returns the ``(v, ω)`` command for the base;
    it is required by, and only used with, ``robot.mode: external``. ``threads``
    casts each scan's beams on that many threads (default: up to 2 cores); the
    output does not depend on it.
    """
    if (controller is None) == (scn.robot.mode == "external"):
        from pomona.errors import ConfigError

        raise ConfigError("robot.mode 'external' needs a controller, and a controller needs robot.mode 'external'")
    if threads is None:
        import os

        threads = min(2, os.cpu_count() or 1)
    sim = Simulation(scn, seed, duration, threads=threads)
    classes: Counter[int] = Counter()
    summary = SimSummary(path=Path(out), scenario=scn.name, seed=sim.seed, duration=sim.duration,
                         scans=len(sim.scan_times), beams_per_scan=sim.profile.n_beams,
                         walkers=len(sim.world.walkers), trees=len(sim.world.trees), objects=len(sim.world.statics))
    cameras = [CameraStream(sim, cfg, lambda t: _ns(scn, t)) for cfg in scn.cameras]
    ins = InsStream(scn.ins, scn.imu_rate_hz, sim.duration, sim.ins_seed) if scn.ins is not None else None
    try:
        bag = BagWriter(out, overwrite=overwrite).open()
        try:
            _record(sim, bag, cameras, summary, classes, progress, controller, ins)
        except KeyboardInterrupt:
            bag.close()  # keep what was simulated: a valid, shorter bag
            n = bag.counts.get("/scan", 0)
            raise KeyboardInterrupt(f"kept the {n} scans simulated so far in {out}") from None
        except BaseException:
            bag.abort()
            raise
        bag.close()
    finally:
        for cam in cameras:
            cam.close()
        sim.lidar.close()
    summary.class_counts = {labels.CLASS_NAMES.get(c, str(c)): int(n) for c, n in sorted(classes.items())}
    return summary


def joint_state_msg(stamp: int, names, position=(), velocity=(), effort=(), frame: str = ""):
    """A ``sensor_msgs/JointState`` (empty arrays: not measured)."""
    return get_typestore().types["sensor_msgs/msg/JointState"](
        header=to_ros.header_msg(stamp, frame), name=list(names), position=np.asarray(position, np.float64),
        velocity=np.asarray(velocity, np.float64), effort=np.asarray(effort, np.float64))


class _RollingEvents:
    """The extra streams of a rolling-lidar run: encoder and truth at 180 Hz (merged in log-time order), wheels.

    Writes the latched ``/truth/extrinsics`` on creation.
    """

    def __init__(self, sim: Simulation, bag: BagWriter) -> None:
        scn, rc, enc = sim.scn, sim.scn.rolling, sim.encoder
        self.sim, self.bag, self.rc = sim, bag, rc
        base = int(scn.start_time_s) * 1_000_000_000
        true_ns = base + np.round(enc.true_time * 1e9).astype(np.int64)
        meas_ns = base + np.round(enc.stamp * 1e9).astype(np.int64)
        n = enc.true_time.size
        ns = np.concatenate((true_ns, meas_ns))
        kind = np.concatenate((np.zeros(n, np.int8), np.ones(n, np.int8)))  # 0 truth, 1 measured
        order = np.lexsort((kind, ns))
        self.ns, self.kind, self.index = ns[order], kind[order], np.concatenate((np.arange(n), np.arange(n)))[order]
        self.j = 0
        t0ns = base
        pose = Pose3D(sim.extrinsic_t, matrix_to_quat(sim.extrinsic_r))
        bag.write(rc.truth_extrinsics_topic, t0ns, to_ros.transform_stamped_msg(
            Transform(t0ns, f"{rc.mount_frame}_rolled", scn.lidar.frame_id, pose)))

    def write_before(self, until_ns: int) -> None:
        """Write the encoder and truth samples logged before ``until_ns``."""
        enc, rc, bag = self.sim.encoder, self.rc, self.bag
        while self.j < self.ns.size and self.ns[self.j] < until_ns:
            stamp, i = int(self.ns[self.j]), int(self.index[self.j])
            if self.kind[self.j] == 0:
                msg = joint_state_msg(stamp, [rc.joint_name], [enc.true_angle[i]], [enc.true_rate[i]])
                bag.write(rc.truth_servo_topic, stamp, msg)
            else:
                bag.write(rc.servo_topic, stamp, joint_state_msg(stamp, [rc.joint_name], [enc.measured_angle[i]]))
            self.j += 1

    def write_wheels(self, stamp: int, v: float, w: float) -> None:
        """The four wheel speeds (rad/s) of the true base motion ``(v, ω)`` with relative noise."""
        robot = self.sim.scn.robot
        noise = self.sim.wheel_rng.normal(0.0, robot.noise.wheel_speed_std, 4)
        speeds = roll.wheel_speeds(v, w, robot.track_width, robot.wheel_radius, noise)
        self.bag.write(self.rc.wheels_topic, stamp, joint_state_msg(stamp, roll.WHEEL_NAMES, velocity=speeds))


def _record(sim: Simulation, bag: BagWriter, cameras: list, summary: SimSummary, classes: Counter,
            progress: Callable[[int, int], None] | None, controller: Controller | None,
            ins: InsStream | None = None) -> None:
    """Write every stream of ``sim`` into ``bag`` in log-time order."""
    scn, tr, frame = sim.scn, sim.traj, sim.scn.lidar.frame_id
    odom_step = max(1, int(round(scn.imu_rate_hz / scn.odom_rate_hz)))
    for topic, msgtype in TOPICS.items():
        bag.add_topic(topic, msgtype, latched=topic in LATCHED)
    for cam in cameras:
        for topic, msgtype in cam.topics().items():
            bag.add_topic(topic, msgtype)
    if ins is not None:
        bag.add_topic(ins.topic, "nav_msgs/msg/Odometry")
    rc = scn.rolling
    if rc is not None:
        for topic, (msgtype, latched) in rolling_topics(rc).items():
            bag.add_topic(topic, msgtype, latched=latched)
    t0ns = _ns(scn, 0.0)
    mount = Pose3D(sim.mount_t, matrix_to_quat(sim.mount_r))
    static = [Transform(t0ns, "base_link", frame, mount, static=True)]
    if rc is not None:  # O3d: on the roll axis, axes of base_link
        static.append(Transform(t0ns, "base_link", rc.mount_frame, Pose3D(sim.mount_t, np.array([0.0, 0.0, 0.0, 1.0])),
                                static=True))
    static += [c.static_transform(t0ns) for c in cameras]
    bag.write("/tf_static", t0ns, to_ros.tf_message(static))
    bag.write("/truth/world", t0ns, world_msg(sim, t0ns))
    events = _RollingEvents(sim, bag) if rc is not None else None
    k_next = 0

    def flush(until_ns: int) -> None:
        nonlocal k_next
        for cam in cameras:
            cam.write_until(bag, until_ns)
        t = tr.t
        n = min(tr.imu_count, int(np.searchsorted(t, sim.duration + 1e-9, side="right")))
        iq, ig, ia, odom, ovw, pos, quat = tr.imu_quat, tr.imu_gyro, tr.imu_accel, tr.odom_xyyaw, tr.odom_vw, tr.position, tr.quat
        while k_next < n and _ns(scn, t[k_next]) <= until_ns:
            k = k_next
            stamp = _ns(scn, t[k])
            if events is not None:
                events.write_before(stamp)
            bag.write("/imu", stamp, to_ros.imu_msg(Imu(stamp, "base_link", iq[k], ig[k], ia[k])))
            if k % odom_step == 0:
                ox, oy, oyaw = odom[k]
                pose = Pose3D(np.array([ox, oy, 0.0]), quat_from_euler(0, 0, oyaw))
                vm, wm = ovw[k]
                bag.write("/odom", stamp, to_ros.odometry_msg(Odometry(stamp, "odom", "base_link", pose, [vm, 0, 0], [0, 0, wm])))
                bag.write("/tf", stamp, to_ros.tf_message([Transform(stamp, "odom", "base_link", pose)]))
                bag.write("/truth/pose", stamp, to_ros.pose_stamped_msg(stamp, "map", Pose3D(pos[k], quat[k])))
                if events is not None:
                    events.write_wheels(stamp, float(tr.v[k]), float(tr.w[k]))
            if ins is not None and ins.due(k):
                bag.write(ins.topic, stamp, ins.message(k, stamp, pos[k], quat[k], float(tr.v[k]), float(tr.w[k])))
            k_next += 1
        if events is not None:
            events.write_before(until_ns + 1)

    for i, t0 in enumerate(sim.scan_times):
        raw = sim.cast_scan(float(t0))
        stamp = _ns(scn, float(t0))
        log = _ns(scn, float(t0) + sim.lidar.scan_duration)
        flush(log)
        scan = sim.laser_scan(raw, float(t0))
        bag.write("/scan", log, to_ros.laserscan_msg(scan))
        bag.write("/truth/beams", log, _beams_msg(raw, stamp, frame))
        bag.write("/truth/people", log, people_msg(sim.people_truth(float(t0), raw), stamp, frame))
        if controller is not None:  # closed loop: the command holds from this scan's arrival
            sim.traj.command = tuple(float(c) for c in controller(scan, float(t0) + sim.lidar.scan_duration))
        classes.update(dict(zip(*np.unique(raw.label, return_counts=True))))
        if progress is not None:
            progress(i + 1, len(sim.scan_times))
    tr.advance_to(sim.duration + 2.0 / scn.imu_rate_hz)
    flush(_ns(scn, sim.duration))
    summary.counts = dict(bag.counts)
