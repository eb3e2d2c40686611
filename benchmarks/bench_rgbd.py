"""RGB-D following: time per 640×480 frame of each stage and of the whole decision (issue 9; seed 001 §3.2.4: ~20 ms).

Renders ``--frames`` frames of ``follow-rgbd`` (640×480 at 15 Hz, RealSense-like depth
noise) with MuJoCo, closed loop as :func:`pomona.followsim.rgbd_runner.run_follow_rgbd`
does it — an :class:`~pomona.follow.rgbd.follower.RgbdFollower` drives the robot, started
on the worker's true box in the first frame where at least 80 % of them is visible —, and
keeps the frames, the wheel-odometry base poses and the camera truth (each walker's
visible box) in memory. Rendering is timed while it happens: the whole
``CameraRenderer.render`` (colour + depth + noise, what the runner pays per frame), and
its parts on separate renderers of the same camera (colour only, depth only, the noise
model alone) and the segmentation truth (simulator only).

Then every stage runs on the cached frames, ``--repeats`` times, with OpenCV held to one
thread (``cv2.setNumThreads(1)``) and again with OpenCV's default thread count; each time
is wall clock (``time.perf_counter``) of one call, and the table gives the median and
90th percentile over all calls of all repeats:

* ``RgbdFrame`` construction (the depth copy and NaN mask every frame pays);
* the visual tracker (``make_tracker``): started on the worker's true box in frame 0, then
  one ``update`` per later frame — KCF at ``scale`` 0.5 (the default) and 1.0, CSRT at 0.5,
  MOSSE at 1.0 (at 0.5 its peak-to-sidelobe test rejects the simulated walker, see
  :mod:`pomona.follow.rgbd.tracker`); with the mean IoU with the true box. KCF at 0.5 runs
  a second time started on ``refine_box`` of that box, which is what the follower's tracker
  holds after frame 0 (an update's cost depends on the box's size, and not monotonically:
  OpenCV's KCF transforms a window of ~2.5× the box with DFTs of whatever size that is);
* on the worker's true box: ``target_depth`` (elliptical mask), ``refine_box`` and
  ``occluded_share``;
* ``pseudo_laser`` and then ``depth_obstacles`` on its scan (corridor + DBSCAN alone);
* the person detectors (``make_detector``): depth (the follower's default, mount from
  the camera) and HOG at ``scale`` 0.5;
* per crop (every walker at least 25 % visible, on its true box): the depth keypoint
  check, the HueSat embedding, and ``Gallery.identify`` on a 7-person × 4-view gallery
  (the worker's and the distractor's HueSat views from four frames, five more persons
  random non-negative unit vectors: the time does not depend on the values) — and the
  three together, the ReID time per crop;
* the whole decision: ``RgbdFollower.on_frame`` over the sequence with a fresh follower
  per repeat, started on the true box of frame 0 (``follower.start``), base pose from
  ``sim.traj``'s odometry as the runner gives it; median, p90 and max, split into the
  lock (``RgbdLock.update``: inside it the tracker's updates and re-initialisations on the
  refined box, the detector and the embedder, timed by wrapping those methods on the
  instance) and the rest (pseudo-laser, DBSCAN obstacles, supervisor, pure pursuit).
  The replay must give the commands of the closed-loop pass (checked and printed).

    .venv/bin/python benchmarks/bench_rgbd.py [--frames 60] [--repeats 3] [--seed 0] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.depth import target_depth
from pomona.follow.rgbd.detector import DetectorConfig, make_detector
from pomona.follow.rgbd.embed import HueSatEmbedder
from pomona.follow.rgbd.follower import RgbdFollower
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.follow.rgbd.gallery import Gallery
from pomona.follow.rgbd.keypoints import DepthKeypointCheck
from pomona.follow.rgbd.pseudolaser import depth_obstacles, pseudo_laser
from pomona.follow.rgbd.refine import occluded_share, refine_box
from pomona.follow.rgbd.tracker import TrackerConfig, make_tracker
from pomona.followsim.rgbd_runner import scenario_camera, sim_camera_model
from pomona.sim.camera import CameraRenderer, far_plane, make_renderer
from pomona.sim.camera_truth import CameraTruth
from pomona.sim.depth_noise import apply_depth_noise
from pomona.sim.recorder import Simulation
from pomona.sim.scenario import load_scenario

SCENARIO = "follow-rgbd"
TARGET = 0  # the worker's walker id
LATENCY = 0.03  # s from exposure to arrival, as run_follow_rgbd's frame_latency
TICK_HZ = 50.0
TRACKERS = (("kcf", 0.5), ("kcf", 1.0), ("csrt", 0.5), ("mosse", 1.0))


@dataclass
class Cached:
    """One rendered frame with what the stages need."""

    t: float
    stamp_ns: int
    received_ns: int
    rgb: np.ndarray
    depth: np.ndarray  # noisy, as the follower sees it
    frame: RgbdFrame
    pose: np.ndarray  # base_link (x, y, yaw) in odom, wheel odometry
    people: list  # [(walker id, visible box, visible fraction, centre in base_link (3,))]
    command: tuple[float, float]  # the closed-loop pass's command after this frame


def render_sequence(n_frames: int, seed: int) -> tuple[list[Cached], dict, object, object]:
    """Closed-loop rendering of ``n_frames`` frames (see the module docstring): frames, render times, camera, config."""
    scn = load_scenario(SCENARIO)
    cam = scenario_camera(scn)
    sim = Simulation(scn, seed)
    model = sim_camera_model(cam)
    cfg = RgbdFollowConfig()
    follower = RgbdFollower(model, cfg)
    ns0 = int(scn.start_time_s) * 1_000_000_000
    period, tick_dt = 1.0 / cam.rate_hz, 1.0 / TICK_HZ
    renderer = CameraRenderer(sim.world, cam, seed=sim.seed)
    truth = CameraTruth(sim.world, cam)
    rgb_only, depth_only = make_renderer(sim.world.model, cam, "rgb"), make_renderer(sim.world.model, cam, "depth")
    far = far_plane(sim.world.model)
    times = {k: [] for k in ("render (CameraRenderer: colour + depth + noise)", "render colour only",
                             "render depth only", "depth noise model", "truth (segmentation renders)")}
    out: list[Cached] = []
    n_tick, i = 0, 0
    try:
        while len(out) < n_frames:
            t0 = i * period
            i += 1
            if t0 + LATENCY > sim.duration:
                raise SystemExit(f"{SCENARIO} ends after {len(out)} frames; ask for fewer --frames")
            t_arrive = t0 + LATENCY
            while n_tick * tick_dt < t_arrive - 1e-9:
                cmd = follower.tick(ns0 + int(round(n_tick * tick_dt * 1e9)))
                sim.traj.command = (cmd.v, cmd.w)
                sim.traj.advance_to((n_tick + 1) * tick_dt)
                n_tick += 1
            sim.pose_world(t0)
            c = time.perf_counter()
            people = truth.people()
            times["truth (segmentation renders)"].append(time.perf_counter() - c)
            tgt = next((p for p in people if p.id == TARGET), None)
            if not out and (tgt is None or tgt.visible_box is None or tgt.visible_fraction < 0.8):
                continue  # before the annotated first frame the robot stands still (the runner's rule)
            c = time.perf_counter()
            rgb, depth = renderer.render()
            times["render (CameraRenderer: colour + depth + noise)"].append(time.perf_counter() - c)
            c = time.perf_counter()
            rgb_only.update_scene(sim.world.data, camera=cam.name)
            rgb2 = rgb_only.render().copy()
            times["render colour only"].append(time.perf_counter() - c)
            c = time.perf_counter()
            depth_only.update_scene(sim.world.data, camera=cam.name)
            clean = depth_only.render().astype(np.float32)
            clean[(clean <= 0) | (clean > cam.depth_max) | (clean >= 0.995 * far) | ~np.isfinite(clean)] = 0.0
            times["render depth only"].append(time.perf_counter() - c)
            c = time.perf_counter()
            apply_depth_noise(clean, rgb2, cam.noise, np.random.default_rng(i))
            times["depth noise model"].append(time.perf_counter() - c)
            stamp, recv = ns0 + int(round(t0 * 1e9)), ns0 + int(round(t_arrive * 1e9))
            frame = RgbdFrame(stamp, rgb, depth)
            k_odom = int(np.clip(np.searchsorted(sim.traj.t, t0), 0, sim.traj.n - 1))
            pose = np.asarray(sim.traj.odom_xyyaw[k_odom], float)  # as run_follow_rgbd's _odom_base_pose
            if not out:
                follower.start(frame, tgt.visible_box)
            step = follower.on_frame(frame, pose, recv).step
            sim.traj.command = (step.command.v, step.command.w)
            out.append(Cached(t0, stamp, recv, rgb, depth, frame, pose,
                              [(p.id, p.visible_box, p.visible_fraction, np.asarray(p.centre_base, float))
                               for p in people], (step.command.v, step.command.w)))
    finally:
        renderer.close()
        truth.close()
        rgb_only.close()
        depth_only.close()
        sim.lidar.close()
    return out, times, model, cfg


def target_box(f: Cached) -> Box | None:
    """The worker's true visible box in ``f`` (None: not in view)."""
    return next((b for i, b, _, _ in f.people if i == TARGET), None)


def stats(seconds: list[float]) -> dict:
    """Median, p90, max (ms) and count of call times (s)."""
    if not seconds:
        return {"median_ms": float("nan"), "p90_ms": float("nan"), "max_ms": float("nan"), "calls": 0}
    a = np.asarray(seconds) * 1e3
    return {"median_ms": float(np.median(a)), "p90_ms": float(np.percentile(a, 90)), "max_ms": float(a.max()),
            "calls": int(a.size)}


def per_call(fn: Callable, items: list, repeats: int) -> list[float]:
    """Wall time of ``fn(item)`` for every item, ``repeats`` times."""
    out = []
    for _ in range(repeats):
        for it in items:
            c = time.perf_counter()
            fn(it)
            out.append(time.perf_counter() - c)
    return out


def bench_tracker(frames: list[Cached], kind: str, scale: float, repeats: int,
                  start: Box) -> tuple[list[float], float]:
    """Update times over the sequence (started on ``start`` in frame 0) and the mean IoU with the true box."""
    times, ious = [], []
    for _ in range(repeats):
        tr = make_tracker(TrackerConfig(kind=kind, scale=scale))
        tr.init(frames[0].rgb, start)
        for f in frames[1:]:
            c = time.perf_counter()
            res = tr.update(f.rgb)
            times.append(time.perf_counter() - c)
            tb = target_box(f)
            ious.append(res.box.iou(tb) if res.box is not None and tb is not None else 0.0)
    return times, float(np.mean(ious))


class Wrapped:
    """Replace ``obj.name`` (an instance attribute) by a timed call collecting into ``self.times``."""

    def __init__(self, obj, name: str) -> None:
        self.times: list[float] = []
        orig = getattr(obj, name)

        def timed(*a, **k):
            c = time.perf_counter()
            try:
                return orig(*a, **k)
            finally:
                self.times.append(time.perf_counter() - c)

        setattr(obj, name, timed)

    def take(self) -> float:
        """The time collected since the last take (s), and reset."""
        s = float(sum(self.times))
        self.times.clear()
        return s


def bench_follower(frames: list[Cached], model, cfg, repeats: int) -> tuple[dict, bool, dict]:
    """``on_frame`` times and the split per part (s per call lists), whether the commands match, lock statuses."""
    parts = {k: [] for k in ("on_frame", "lock", "tracker update", "tracker re-init", "detector", "embed + keypoints")}
    same, statuses = True, {}
    for _ in range(repeats):
        fol = RgbdFollower(model, cfg)
        lock = fol.lock
        w_lock = Wrapped(lock, "update")
        w_upd, w_init = Wrapped(lock.tracker, "update"), Wrapped(lock.tracker, "init")
        w_det = Wrapped(lock.detector, "detect") if lock.detector is not None else None
        w_emb = Wrapped(lock, "_embed_checked")
        fol.start(frames[0].frame, target_box(frames[0]))
        w_init.take()  # the start's init is not a per-frame cost
        statuses = {}
        for f in frames:
            c = time.perf_counter()
            rstep = fol.on_frame(f.frame, f.pose, f.received_ns)
            parts["on_frame"].append(time.perf_counter() - c)
            for key, w in (("lock", w_lock), ("tracker update", w_upd), ("tracker re-init", w_init),
                           ("detector", w_det), ("embed + keypoints", w_emb)):
                parts[key].append(w.take() if w is not None else 0.0)
            cmd = rstep.step.command
            same &= bool(np.allclose((cmd.v, cmd.w), f.command, atol=1e-12))
            statuses[rstep.lock.status] = statuses.get(rstep.lock.status, 0) + 1
    return parts, same, statuses


def stage_times(frames: list[Cached], model, cfg, repeats: int, gallery: Gallery, embedder) -> dict:
    """Every stage's per-call times (s) on the cached frames (one thread setting)."""
    out: dict[str, list[float]] = {}
    extra: dict[str, str] = {}
    out["RgbdFrame construction"] = per_call(lambda f: RgbdFrame(f.stamp_ns, f.rgb, f.depth), frames, repeats)
    true0 = target_box(frames[0])
    refined0 = refine_box(frames[0].depth, true0, target_depth(frames[0].depth, true0, cfg.depth).depth, model,
                          cfg.refine, cfg.depth)
    runs = [(kind, scale, true0, "") for kind, scale in TRACKERS]
    if refined0 is not None:  # what the lock hands the tracker after frame 0 (RgbdLock._refine re-initialises it)
        runs.append(("kcf", 0.5, refined0, ", started on the refined box"))
    for kind, scale, start, label in runs:
        t, iou = bench_tracker(frames, kind, scale, repeats, start)
        name = f"tracker {kind} update, scale {scale:g}{label}"
        out[name] = t
        extra[name] = f"mean IoU {iou:.2f} with the true box; start box {start.w:.0f}×{start.h:.0f} px"
    boxed = [(f, target_box(f)) for f in frames if target_box(f) is not None]
    out["target depth (elliptical mask)"] = per_call(lambda fb: target_depth(fb[0].depth, fb[1], cfg.depth), boxed,
                                                     repeats)
    zs = [(f, b, target_depth(f.depth, b, cfg.depth).depth) for f, b in boxed]
    out["refine_box"] = per_call(lambda x: refine_box(x[0].depth, x[1], x[2], model, cfg.refine, cfg.depth), zs,
                                 repeats)
    out["occluded_share"] = per_call(lambda x: occluded_share(x[0].depth, x[1], x[2], cfg.refine, cfg.depth), zs,
                                     repeats)
    out["pseudo_laser"] = per_call(lambda f: pseudo_laser(f.depth, model, cfg.pseudo_laser), frames, repeats)
    scans = [(f, pseudo_laser(f.depth, model, cfg.pseudo_laser),
              next((c[:2] for i, _, _, c in f.people if i == TARGET), None)) for f in frames]
    out["depth_obstacles (DBSCAN, scan given)"] = per_call(
        lambda x: depth_obstacles(x[0].depth, model, cfg.follow, cfg.pseudo_laser, x[2], scan=x[1]), scans, repeats)
    k, mount = model.K, model.config
    dc = cfg.detector.model_copy(update={"depth": cfg.detector.depth.model_copy(update={
        "camera_height": float(mount.xyz[2]), "camera_pitch_deg": float(mount.rpy_deg[1])})})
    dets = {"detector depth": make_detector(dc, fx=k[0, 0], fy=k[1, 1], cx=k[0, 2], cy=k[1, 2]),
            "detector HOG, scale 0.5": make_detector(DetectorConfig(kind="hog"))}
    for name, det in dets.items():
        out[name] = per_call(lambda f, d=det: d.detect(f.rgb, f.depth), frames, repeats)
        found = [len(det.detect(f.rgb, f.depth)) for f in frames]
        extra[name] = f"{np.mean(found):.2f} boxes/frame"
    crops = [(f, b) for f in frames for _, b, frac, _ in f.people if b is not None and frac >= 0.25]
    kp = DepthKeypointCheck(cfg.keypoints.depth)
    out["keypoint check (depth), per crop"] = per_call(lambda x: kp.check(x[0].rgb, x[0].depth, x[1]), crops, repeats)
    extra["keypoint check (depth), per crop"] = (
        f"{np.mean([kp.check(f.rgb, f.depth, b).ok for f, b in crops]):.0%} pass")
    out["HueSat embed, per crop"] = per_call(lambda x: embedder.embed(x[0].rgb, x[0].depth, x[1]), crops, repeats)
    embs = [embedder.embed(f.rgb, f.depth, b) for f, b in crops]
    out["gallery identify (7 persons × 4 views)"] = per_call(gallery.identify, embs, repeats)

    def reid(x):  # the whole cost of one crop, whatever the check says (the lock skips the embedding on a fail)
        kp.check(x[0].rgb, x[0].depth, x[1])
        gallery.identify(embedder.embed(x[0].rgb, x[0].depth, x[1]))

    out["ReID per crop (keypoint check + embed + identify)"] = per_call(reid, crops, repeats)
    parts, same, statuses = bench_follower(frames, model, cfg, repeats)
    for key, val in parts.items():
        out["decision: " + key if key != "on_frame" else "whole decision: RgbdFollower.on_frame"] = val
    tot, lock = np.sum(parts["on_frame"]), np.sum(parts["lock"])
    out["decision: rest (pseudo-laser, obstacles, supervisor, pursuit)"] = list(
        np.asarray(parts["on_frame"]) - np.asarray(parts["lock"]))
    extra["whole decision: RgbdFollower.on_frame"] = (
        f"lock {lock / tot:.0%} of the time; replay = closed loop: {'yes' if same else 'NO'}; "
        f"statuses {statuses}")
    return {"times": out, "notes": extra, "replay_matches": same}


def build_gallery(frames: list[Cached], embedder) -> Gallery:
    """7 persons × 4 views: the worker and the distractor from four frames each, five random persons."""
    g = Gallery.for_embedder(embedder)
    rng = np.random.default_rng(7)
    for wid, name in ((0, "worker"), (1, "distractor")):
        seen = [(f, b) for f in frames for i, b, frac, _ in f.people if i == wid and b is not None and frac >= 0.5]
        picks = [seen[j] for j in np.linspace(0, len(seen) - 1, 4).astype(int)] if seen else []
        for f, b in picks:
            g.add(name, embedder.embed(f.rgb, f.depth, b))
        for _ in range(4 - len(picks)):
            g.add(name, np.abs(rng.standard_normal(embedder.dim)))
    for p in range(5):
        for _ in range(4):
            g.add(f"person{p + 2}", np.abs(rng.standard_normal(embedder.dim)))
    return g


def main() -> None:
    """Render, time, print the table (and write the JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60, help="frames rendered and timed (15 Hz)")
    ap.add_argument("--repeats", type=int, default=3, help="passes over the frames per stage and thread setting")
    ap.add_argument("--seed", type=int, default=0, help="scenario seed")
    ap.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    args = ap.parse_args()
    if args.frames < 2 or args.repeats < 1:
        ap.error("--frames must be ≥ 2 and --repeats ≥ 1")
    import cv2

    command = "MUJOCO_GL=" + os.environ.get("MUJOCO_GL", "") + " " + " ".join([sys.executable, *sys.argv])
    load0 = os.getloadavg()
    wall0 = time.perf_counter()
    default_threads = cv2.getNumThreads()
    frames, render_times, model, cfg = render_sequence(args.frames, args.seed)
    render_s = time.perf_counter() - wall0
    embedder = HueSatEmbedder(cfg.embedder.huesat)
    gallery = build_gallery(frames, embedder)
    modes = {}
    for threads in (1, default_threads):
        cv2.setNumThreads(threads)
        modes[f"{threads} thread{'s' if threads > 1 else ''}"] = stage_times(frames, model, cfg, args.repeats,
                                                                              gallery, embedder)
    cv2.setNumThreads(default_threads)
    load1 = os.getloadavg()
    names = list(modes)
    print(f"{SCENARIO}, seed {args.seed}: {len(frames)} frames 640×480 from t = {frames[0].t:.2f} s, "
          f"{args.repeats} repeats; rendered in {render_s:.1f} s, total {time.perf_counter() - wall0:.1f} s")
    print(f"OpenCV {cv2.__version__} (default {default_threads} threads), numpy {np.__version__}, "
          f"Python {platform.python_version()}, {os.cpu_count()} CPUs; load average {load0[0]:.2f} before, "
          f"{load1[0]:.2f} after")
    print(f"command: {command}\n")
    print("| stage | " + " | ".join(f"median ms ({n}) | p90 ms ({n})" for n in names) + " | calls | note |")
    print("|---|" + "---:|---:|" * len(names) + "---:|---|")
    for stage, ts in render_times.items():
        s = stats(ts)
        print(f"| {stage} | {s['median_ms']:.2f} | {s['p90_ms']:.2f} |" + " | |" * (len(names) - 1)
              + f" {s['calls']} | simulator |")
    rows = {}
    for stage in modes[names[0]]["times"]:
        st = [stats(modes[n]["times"][stage]) for n in names]
        rows[stage] = {n: s for n, s in zip(names, st)}
        note = modes[names[0]]["notes"].get(stage, "")
        cells = " | ".join(f"{s['median_ms']:.2f} | {s['p90_ms']:.2f}" for s in st)
        print(f"| {stage} | {cells} | {st[0]['calls']} | {note} |")
    whole = [rows["whole decision: RgbdFollower.on_frame"][n] for n in names]
    print("\nwhole decision max ms: " + ", ".join(f"{n} {s['max_ms']:.1f}" for n, s in zip(names, whole)))
    if args.json:
        doc = {"scenario": SCENARIO, "seed": args.seed, "frames": len(frames), "repeats": args.repeats,
               "first_frame_t": frames[0].t, "command": command, "opencv": cv2.__version__,
               "default_threads": default_threads, "cpus": os.cpu_count(), "load_before": load0,
               "load_after": load1, "render_s": render_s,
               "render": {k: stats(v) for k, v in render_times.items()}, "stages": rows,
               "notes": {n: modes[n]["notes"] for n in names},
               "replay_matches": {n: modes[n]["replay_matches"] for n in names}}
        with open(args.json, "w") as fh:
            json.dump(doc, fh, indent=1)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
