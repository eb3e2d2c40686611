"""What the ROS 2 front end costs the RGB-D follow node, and what best-effort images lose between processes.

A simulated closed-loop RGB-D run (``follow-rgbd``, 640 × 480 colour + aligned depth at
15 Hz, written by ``pomona follow sim --sensor rgbd --out``) is published frame by frame
by this script's rclpy peer to ``pomona ros follow-rgbd`` in its own process (Fast DDS,
loopback), each frame restamped as it is sent:

* **offline**: ``RgbdFollower.on_frame`` on the same frames in this process, back to back;
* **pipeline in the node**: the same object's time inside the node (logged at shutdown);
* **publish → target**: one frame at a time (lockstep), from the ``publish()`` of its
  colour image to the arrival of the node's ``follow/target`` carrying that frame's stamp
  (frames without a target are not counted); minus the pipeline in the node, what the
  front end adds — converting two images (2.1 MB), pairing, DDS both ways;
* **answered at a rate**: the frames published at 15 and 30 Hz, with the images best
  effort (``image_qos:=sensor``, the default) and reliable: how many frames the node
  paired and handled.

Run inside the loopback-only namespace, on a quiet machine, with Fast DDS's default
transports, its ``LARGE_DATA`` builtin transports, and the packaged profile
(``pomona ros fastdds-profile``: a 32 MB shared-memory segment); the environment
reaches the node, which this script starts::

    MUJOCO_GL=osmesa scripts/isolated .venv/bin/python benchmarks/bench_ros_rgbd.py
    FASTDDS_BUILTIN_TRANSPORTS=LARGE_DATA MUJOCO_GL=osmesa scripts/isolated .venv/bin/python benchmarks/bench_ros_rgbd.py
    FASTRTPS_DEFAULT_PROFILES_FILE=$(.venv/bin/pomona ros fastdds-profile) MUJOCO_GL=osmesa \
        scripts/isolated .venv/bin/python benchmarks/bench_ros_rgbd.py
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.ros.harness import connected_peer, start_node, stop_node  # noqa: E402

COLOUR, DEPTH, INFO = "camera/color/image_raw", "camera/depth/image_raw", "camera/color/camera_info"
IMAGE = "sensor_msgs/msg/Image"


def record(path: Path, duration: float) -> None:
    """The simulated run to replay (skipped when ``path`` exists)."""
    from typer.testing import CliRunner

    from pomona.cli.main import app

    if path.exists():
        return
    res = CliRunner().invoke(app, ["follow", "sim", "follow-rgbd", "--sensor", "rgbd", "--seed", "0", "--duration",
                                   str(duration), "--json", str(path.with_suffix(".json")), "--out", str(path), "-q"])
    if res.exit_code != 0:
        raise SystemExit(res.output)


def load(path: Path):
    """The frames' messages ``[(colour msg, depth msg)]``, the camera info's CDR, the mount parameter, the camera."""
    from pomona.follow.rgbd.camera import mount_from_optical
    from pomona.follow.rgbd.replay import camera_from_recording, rgbd_topics
    from pomona.geometry import se3_matrix
    from pomona.io.reader import open_recording
    from pomona.ros.wire import encode

    with open_recording(path) as rec:
        msgs = [(m.topic, m.msg) for m in rec.messages(["/" + COLOUR, "/" + DEPTH])]
        info = encode(next(m.msg for m in rec.messages(["/" + INFO])), "sensor_msgs/msg/CameraInfo")
        m = rec.tf_buffer().lookup("base_link", "camera_optical_frame")
        camera = camera_from_recording(rec, rgbd_topics(rec))
    xyz, rpy = mount_from_optical(se3_matrix(m.position, m.quaternion))
    colour = [m for t, m in msgs if t == "/" + COLOUR]
    depth = {(m.header.stamp.sec, m.header.stamp.nanosec): m for t, m in msgs if t == "/" + DEPTH}
    pairs = [(c, depth[(c.header.stamp.sec, c.header.stamp.nanosec)]) for c in colour
             if (c.header.stamp.sec, c.header.stamp.nanosec) in depth]
    return pairs, info, "[" + ",".join(repr(float(v)) for v in (*xyz, *rpy)) + "]", camera


def offline_ms(pairs, camera) -> np.ndarray:
    """Per-frame time (ms) of a fresh ``RgbdFollower`` (acquiring, as the node) on the frames, back to back."""
    from pomona.follow.rgbd.config import RgbdFollowConfig
    from pomona.follow.rgbd.follower import RgbdFollower
    from pomona.follow.rgbd.frame import RgbdFrame
    from pomona.follow.rgbd.pairing import depth_metres, rgb_array
    from pomona.io.images import image_from_msg

    cfg = RgbdFollowConfig()
    cfg.lock.acquire = True
    follower = RgbdFollower(camera, cfg)
    out = []
    for c, d in pairs:
        ci, di = image_from_msg(c), image_from_msg(d)
        frame = RgbdFrame(ci.stamp_ns, rgb_array(ci), depth_metres(di))
        t = time.perf_counter()
        follower.on_frame(frame, None, frame.stamp_ns)
        out.append(time.perf_counter() - t)
    return np.array(out) * 1e3


def _send(peer, pair, info: bytes) -> tuple[int, float]:
    """Publish one frame's two images restamped now, and the camera info (as a driver does with every frame);
    ``(stamp, perf_counter before the first publish)``."""
    from pomona.ros.wire import encode

    now = time.time_ns()
    data = []
    for msg in pair:
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 10**9)
        data.append(encode(msg, IMAGE))
    t = time.perf_counter()
    for topic, raw in zip((COLOUR, DEPTH), data):
        peer.pubs[topic].publish(raw)
    peer.pubs[INFO].publish(info)
    return now, t


def run_node(pairs, info: bytes, mount: str, qos: str, rate: float | None, log_dir: Path) -> dict:
    """One node run: lockstep (``rate`` None: latency per frame) or at ``rate`` Hz; the node's log figures."""
    proc = start_node(["follow-rgbd", "--ros-args", "-p", f"camera_mount:={mount}", "-p", f"color_topic:={COLOUR}",
                       "-p", f"depth_topic:={DEPTH}", "-p", f"info_topic:={INFO}", "-p", f"image_qos:={qos}",
                       "-p", "config.follow.supervisor.stale_after_s:=5.0"], log_dir)  # slow deliveries must not hide targets
    lat = []
    try:
        arrived: dict[int, float] = {}
        peer = connected_peer(log_dir, {"follow/state": "std_msgs/msg/String"},
                              {COLOUR: IMAGE, DEPTH: IMAGE, INFO: "sensor_msgs/msg/CameraInfo"}, timeout=60.0,
                              input_qos=qos, name=f"bench_peer_{log_dir.name}".replace("-", "_").replace(".", "_"))
        peer.collect("follow/target", "geometry_msgs/msg/PointStamped", on_msg=lambda m: arrived.setdefault(
            m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, time.perf_counter()))
        peer.pubs[INFO].publish(info)
        peer.spin_until(lambda: False, 0.5)
        got = peer.got["follow/state"]
        for pair in pairs:
            n = len(got)
            stamp, t = _send(peer, pair, info)
            if rate is None:
                peer.spin_until(lambda: len(got) > n, 2.0)  # the state comes last, also without a target
                peer.spin_until(lambda: False, 0.01)
                if stamp in arrived:
                    lat.append((arrived[stamp] - t) * 1e3)
            else:
                peer.spin_until(lambda: False, max(0.0, t + 1.0 / rate - time.perf_counter()))
        peer.spin_until(lambda: False, 1.0)
        peer.destroy()
    finally:
        stop_node(proc)
    log = (log_dir / "node.log").read_text()
    pipe = re.search(r"pipeline ([\d.]+) / ([\d.]+) ms over (\d+)", log)
    return {"latency": np.array(lat), "pipeline_ms": float(pipe.group(1)) if pipe else float("nan"),
            "handled": int(pipe.group(3)) if pipe else 0, "sent": len(pairs)}


def main() -> None:
    """Measure and print the table (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bag", type=Path, default=Path(tempfile.gettempdir()) / "pomona_bench_rgbd.mcap")
    ap.add_argument("--duration", type=float, default=4.0, help="seconds of simulated run (15 frames/s)")
    ap.add_argument("--qos", nargs="+", default=["reliable", "sensor"], help="image QoS kinds to measure")
    ap.add_argument("--rates", nargs="*", type=float, default=[15.0, 30.0], help="paced rates (Hz); none: skip")
    ap.add_argument("--logs", type=Path, default=None, help="keep the nodes' logs in this folder")
    args = ap.parse_args()
    import rclpy

    rclpy.init()
    record(args.bag, args.duration)
    pairs, info, mount, camera = load(args.bag)
    off = offline_ms(pairs, camera)
    print(f"Fast DDS builtin transports: {os.environ.get('FASTDDS_BUILTIN_TRANSPORTS', 'DEFAULT')}; profile: "
          f"{os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE', 'none')}")
    print(f"{len(pairs)} frames of {args.bag}; offline RgbdFollower.on_frame median {np.median(off):.2f} ms, "
          f"p99 {np.percentile(off, 99):.2f} ms")
    with tempfile.TemporaryDirectory() as tmp:
        if args.logs is not None:
            args.logs.mkdir(parents=True, exist_ok=True)
            tmp = str(args.logs)
        print("| images | frames with a target | offline median (ms) | pipeline in the node, median (ms) | publish → "
              "target median / p99 (ms) | added over the pipeline in the node (ms) |")
        print("|---|---|---|---|---|---|")
        for qos in args.qos:
            d = Path(tmp) / f"lat-{qos}"
            d.mkdir(exist_ok=True)
            r = run_node(pairs, info, mount, qos, None, d)
            lat = r["latency"]
            if lat.size == 0:
                print(f"| {qos} | 0 of {r['sent']} | {np.median(off):.2f} | {r['pipeline_ms']:.2f} | – | – |")
                continue
            print(f"| {qos} | {len(lat)} of {r['sent']} | {np.median(off):.2f} | {r['pipeline_ms']:.2f} | "
                  f"{np.median(lat):.2f} / {np.percentile(lat, 99):.2f} | **{np.median(lat) - r['pipeline_ms']:.2f}** |")
        if not args.rates:
            return
        print()
        print("| images | rate (Hz) | frames sent | frames handled by the node |")
        print("|---|---|---|---|")
        for qos in args.qos:
            for rate in args.rates:
                d = Path(tmp) / f"rate-{qos}-{rate:g}"
                d.mkdir(exist_ok=True)
                r = run_node(pairs, info, mount, qos, rate, d)
                print(f"| {qos} | {rate:g} | {r['sent']} | {r['handled']} ({100 * r['handled'] / r['sent']:.0f} %) |")


if __name__ == "__main__":
    main()
