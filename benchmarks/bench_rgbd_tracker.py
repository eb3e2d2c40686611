"""RGB-D tracker and person detectors on rendered frames: time per call at 640×480, and accuracy.

Renders ``follow-yard`` (robot at the origin, an RGB-D camera 0.55 m ahead of its centre,
1.0 m up, 58° vertical field of view) at 15 Hz from t = 1.5 s, while the worker walks
away from 2.6 m to ~6 m and the distractor walks towards the robot. Frames are rendered
before any clock starts. Then:

* each classical tracker (seed 001 §2.2.1; DiMP's weights are not available) starts on
  the worker's true box and updates on every following frame, at ``scale`` 1.0 and 0.5:
  median and p90 wall time per ``update`` (ms), mean and lowest IoU with the true box,
  median appearance score;
* the HOG people detector at 320×240 (``scale`` 0.5) and at full size, and the depth
  people detector (without and with RealSense-like depth noise): median and p90 time per
  ``detect``, recall and precision against the walkers' true boxes within 8 m
  (a detection matches with IoU ≥ 0.5).

True boxes: 0.5 m wide, from the ground to the walker's height, projected with the
camera's intrinsics. Times are wall clock (``time.perf_counter``) with OpenCV held to
``--threads`` threads (default 1: one core, comparable with the seed's per-frame ~20 ms).

    MUJOCO_GL=osmesa .venv/bin/python benchmarks/bench_rgbd_tracker.py [--frames 60] [--threads 1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.detector import DepthPeopleDetector, HogConfig, HogPeopleDetector
from pomona.follow.rgbd.tracker import OpenCVTracker, TrackerConfig
from pomona.sim.camera import CameraConfig, CameraRenderer, intrinsics
from pomona.sim.depth_noise import DepthNoiseConfig, apply_depth_noise
from pomona.sim.recorder import Simulation
from pomona.sim.scenario import load_scenario

CAM_XYZ = (0.55, 0.0, 1.0)
KINDS = ("kcf", "csrt", "mosse", "mil")
MAX_RANGE = 8.0  # people beyond are neither required nor false positives (seed 001 follows within 6 m)


def render(times: np.ndarray):
    """``[(rgb, depth, {walker id: true box})]`` at ``times`` and the intrinsics ``(fx, fy, cx, cy)``."""
    cam = CameraConfig(name="camera", xyz=CAM_XYZ, rate_hz=15)
    scn = load_scenario("follow-yard")
    sim = Simulation(scn.model_copy(update={"cameras": [cam]}), 0, 12.0)
    K = intrinsics(cam)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    frames = []
    with CameraRenderer(sim.world, cam) as r:
        for t in times:
            sim.pose_world(float(t))
            rgb, depth = r.render()
            boxes = {}
            for w in sim.world.walkers:
                px, py = w.script.position(float(t))
                z, x = px - CAM_XYZ[0], -py
                if z <= 0.5:
                    continue
                b = Box.from_corners(cx + fx * (x - 0.25) / z, cy + fy * (CAM_XYZ[2] - w.body.height) / z,
                                     cx + fx * (x + 0.25) / z, cy + fy * CAM_XYZ[2] / z)
                clipped = b.clip(rgb.shape[1], rgb.shape[0])
                if clipped is not None and clipped.area >= 0.5 * b.area:
                    boxes[w.id] = (clipped, z <= MAX_RANGE)  # (box, whether a detector must find it)
            frames.append((rgb, depth, boxes))
    return frames, (fx, fy, cx, cy)


def stats_ms(times: list[float]) -> tuple[float, float]:
    """Median and 90th percentile of ``times`` (s), in ms."""
    a = np.asarray(times) * 1e3
    return float(np.median(a)), float(np.percentile(a, 90))


def bench_tracker(frames, kind: str, scale: float):
    """Per-update times, IoU with the worker's (walker 0) true box, whether its centre is inside it, and scores."""
    tracker = OpenCVTracker(TrackerConfig(kind=kind, scale=scale))
    rgb0, _, truth0 = frames[0]
    tracker.init(rgb0, truth0[0][0])
    times, ious, inside, scores = [], [], [], []
    for rgb, _, truth in frames[1:]:
        t0 = time.perf_counter()
        res = tracker.update(rgb)
        times.append(time.perf_counter() - t0)
        t = truth[0][0]
        ious.append(res.box.iou(t) if res.box is not None else 0.0)
        inside.append(res.box is not None and t.x <= res.box.centre[0] <= t.x + t.w
                      and t.y <= res.box.centre[1] <= t.y + t.h)
        scores.append(res.score)
    return times, ious, inside, scores


def bench_detector(det, frames, depth_of=None):
    """Per-call times and (true positives, false positives, misses) over ``frames``.

    A detection with IoU ≥ 0.5 with a person's true box matches it (each person once); matching a person
    beyond ``MAX_RANGE`` counts neither way, and such people are not required.
    """
    times, tp, fp, fn = [], 0, 0, 0
    for k, (rgb, depth, truth) in enumerate(frames):
        d = depth_of(k, rgb, depth) if depth_of else depth
        t0 = time.perf_counter()
        found = det.detect(rgb, d)
        times.append(time.perf_counter() - t0)
        free = dict(truth)
        for p in found:
            best = max(free, key=lambda i: p.box.iou(free[i][0]), default=None)
            if best is not None and p.box.iou(free[best][0]) >= 0.5:
                tp += int(free.pop(best)[1])
            else:
                fp += 1
        fn += sum(1 for _, required in free.values() if required)
    return times, (tp, fp, fn)


def main() -> None:
    """Render, run and print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60, help="tracker updates (at 15 Hz from t = 1.5 s)")
    ap.add_argument("--threads", type=int, default=1, help="OpenCV threads (0: OpenCV's default)")
    args = ap.parse_args()
    import cv2

    if args.threads > 0:
        cv2.setNumThreads(args.threads)
    t0 = time.perf_counter()
    track_frames, K = render(1.5 + np.arange(args.frames + 1) / 15.0)
    det_frames, _ = render(np.arange(1.0, 8.51, 0.25))
    print(f"rendered {len(track_frames) + len(det_frames)} frames 640×480 in {time.perf_counter() - t0:.1f} s; "
          f"OpenCV {cv2.__version__}, {cv2.getNumThreads()} thread(s)")

    print(f"\ntracker on the worker, {args.frames} updates (t = 1.5–{1.5 + args.frames / 15:.1f} s, 2.6 → "
          f"{track_frames[-1][2][0][0].h:.0f} px tall)")
    print(f"{'kind':6s} {'scale':>5s} {'median ms':>10s} {'p90 ms':>7s} {'mean IoU':>9s} {'min IoU':>8s} "
          f"{'centre in':>10s} {'lost':>5s} {'median score':>13s}")
    for kind in KINDS:
        for scale in (1.0, 0.5):
            times, ious, inside, scores = bench_tracker(track_frames, kind, scale)
            med, p90 = stats_ms(times)
            lost = sum(1 for i in ious if i == 0.0)
            print(f"{kind:6s} {scale:5.1f} {med:10.2f} {p90:7.2f} {np.mean(ious):9.2f} {min(ious):8.2f} "
                  f"{np.mean(inside):10.0%} {lost:5d} {np.median(scores):13.2f}")

    fx, fy, cx, cy = K
    noise = DepthNoiseConfig()

    def noisy(k, rgb, depth):
        return apply_depth_noise(depth, rgb, noise, np.random.default_rng(k))

    n_true = sum(req for f in det_frames for _, req in f[2].values())
    print(f"\nperson detectors, {len(det_frames)} frames (t = 1.0–8.5 s every 0.25 s), "
          f"{n_true} people within {MAX_RANGE:g} m")
    print(f"{'detector':28s} {'median ms':>10s} {'p90 ms':>7s} {'recall':>7s} {'precision':>10s}")
    rows = [("HOG 320×240 (scale 0.5)", HogPeopleDetector(), None),
            ("HOG 640×480 (scale 1.0)", HogPeopleDetector(HogConfig(scale=1.0)), None),
            ("depth (exact depth)", DepthPeopleDetector(None, fx, fy, cx, cy), None),
            ("depth (RealSense-like noise)", DepthPeopleDetector(None, fx, fy, cx, cy), noisy)]
    for name, det, depth_of in rows:
        times, (tp, fp, fn) = bench_detector(det, det_frames, depth_of)
        med, p90 = stats_ms(times)
        print(f"{name:28s} {med:10.2f} {p90:7.2f} {tp / max(tp + fn, 1):7.2f} {tp / max(tp + fp, 1):10.2f}")


if __name__ == "__main__":
    main()
