"""``make demo`` / ``pomona demo``: the main job on the built-in default.

First version (foundation): simulate a short ``citrus-following`` run, write the
MCAP, read it back through :mod:`pomona.io` like any user recording, draw a
top-down PNG of a few scans coloured by ground-truth class with people and
trunks marked, and write a short text and JSON summary. Later pipelines add
their stages here.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pomona.errors import InputError

SCENARIO = "citrus-following"
FOLLOW_SCENARIO = "follow-yard"
WORKER_ID = 0


@dataclass
class DemoResult:
    """Where the demo wrote its files, and its summary as text and as a dict."""

    bag: Path
    picture: Path
    summary_json: Path
    text: str
    summary: dict


def _xyz(p) -> np.ndarray:
    return np.array([p.x, p.y, p.z], dtype=float)


def _quat(q) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w], dtype=float)


@dataclass
class _Recorded:
    scans: list
    labels: list[np.ndarray]
    people: list[list]
    pose_t: np.ndarray
    pose_xyz: np.ndarray
    pose_q: np.ndarray
    world: object
    mount: object
    read_seconds: float


def _read_back(bag: Path) -> _Recorded:
    """Read the demo's bag through pomona.io, as any user recording would be."""
    from pomona.io.reader import open_recording

    t0 = time.perf_counter()
    with open_recording(bag) as rec:
        scans = list(rec.scans("/scan"))
        labels = [np.asarray(m.msg.label) for m in rec.messages("/truth/beams")]
        people = [list(m.msg.people) for m in rec.messages("/truth/people")]
        poses = [m.msg for m in rec.messages("/truth/pose")]
        world = next(m.msg for m in rec.messages("/truth/world"))
        tf = rec.tf_buffer()
    read_s = time.perf_counter() - t0
    if not scans or len(labels) != len(scans):
        raise InputError(f"expected one /truth/beams per /scan, got {len(labels)} for {len(scans)}", path=bag)
    stamps = np.array([p.header.stamp.sec * 1_000_000_000 + p.header.stamp.nanosec for p in poses], dtype=np.int64)
    mount = tf.lookup("base_link", scans[0].frame_id, scans[0].stamp_ns)
    return _Recorded(scans, labels, people, stamps, np.array([_xyz(p.pose.position) for p in poses]),
                     np.array([_quat(p.pose.orientation) for p in poses]), world, mount, read_s)


def _laser_in_map(rec: _Recorded, stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
    from pomona.geometry import interp_quaternions, interp_series, quat_to_matrix

    pos = interp_series(np.array([stamp_ns]), rec.pose_t, rec.pose_xyz)[0]
    rot = quat_to_matrix(interp_quaternions(np.array([stamp_ns]), rec.pose_t, rec.pose_q)[0])
    m_rot = rec.mount.as_matrix()[:3, :3]
    return pos + rot @ rec.mount.position, rot @ m_rot


def _detect(rec: _Recorded) -> tuple[list[list], dict]:
    """Run the shipped ``torso`` detector on every scan; score it against the truth."""
    from pomona.people.detector import PersonDetector

    det = PersonDetector("torso")
    per_scan, found, false = [], 0, 0
    for scan, people in zip(rec.scans, rec.people):
        dets = det.detect(scan)
        per_scan.append(dets)
        truth = np.array([[p.torso_center.x, p.torso_center.y] for p in people]).reshape(-1, 2)
        worker = [p for p in people if p.id == WORKER_ID]
        if worker:
            w = np.array([worker[0].torso_center.x, worker[0].torso_center.y])
            found += any(np.hypot(d.x - w[0], d.y - w[1]) < 0.3 for d in dets)
        for d in dets:
            if not len(truth) or np.min(np.hypot(truth[:, 0] - d.x, truth[:, 1] - d.y)) > 0.6:
                false += 1
    n = len(rec.scans)
    return per_scan, {"model": "torso", "worker_found_scans": found, "scans": n,
                      "false_detections_per_scan": round(false / n, 3)}


def _scene(rec: _Recorded, n_layers: int = 4, detections: list | None = None):
    from pomona.viz.topdown import Scene, ScanLayer

    trees = np.array([[t.x, t.y, t.trunk_radius, t.crown_radius] for t in rec.world.trees]).reshape(-1, 4)
    objects = []
    for o in rec.world.objects:
        q = _quat(o.pose.orientation)
        yaw = float(np.arctan2(2 * (q[3] * q[2] + q[0] * q[1]), 1 - 2 * (q[1] ** 2 + q[2] ** 2)))
        objects.append((o.pose.position.x, o.pose.position.y, o.size.x, o.size.y, yaw, o.kind))
    layers = []
    picks = np.unique(np.linspace(0, len(rec.scans) - 1, n_layers).round().astype(int))
    for i in picks:
        scan = rec.scans[i]
        mask = scan.valid_mask()
        pts = scan.points(valid_only=False)[mask]
        pos, rot = _laser_in_map(rec, scan.stamp_ns)
        world_pts = np.column_stack((pts, np.zeros(len(pts)))) @ rot.T + pos
        layers.append(ScanLayer(world_pts[:, :2], rec.labels[i][mask], (pos[0], pos[1])))
    last = rec.scans[-1]
    mask = last.valid_mask()
    people_last = rec.people[-1]
    return Scene(
        title=f"{rec.world.scenario}: {len(picks)} scans in the map frame, coloured by true class",
        trees=trees,
        objects=objects,
        robot_path=rec.pose_xyz[:, :2],
        map_scans=layers,
        people_map=[(p.id, p.torso_center_map.x, p.torso_center_map.y) for p in people_last],
        laser_scan=ScanLayer(last.points(valid_only=False)[mask], rec.labels[-1][mask]),
        people_laser=[(p.id, p.torso_center.x, p.torso_center.y) for p in people_last],
        detections_laser=[(d.x, d.y, d.score) for d in (detections[-1] if detections else [])],
    )


def summarise(rec: _Recorded, sim_summary, sim_seconds: float) -> dict:
    """Numbers a user checks first: what was simulated, what the lidar saw, how fast it ran."""
    from pomona.sim.labels import CLASS_NAMES

    all_labels = np.concatenate(rec.labels)
    valid = np.concatenate([s.valid_mask() for s in rec.scans])
    seen = {}
    for frame in rec.people:
        for p in frame:
            d = seen.setdefault(p.id, {"scans_present": 0, "scans_torso_hit": 0, "distances": [], "torso_beams": []})
            d["scans_present"] += 1
            if p.beams_on_torso > 0:
                d["scans_torso_hit"] += 1
                d["torso_beams"].append(p.beams_on_torso)
            d["distances"].append(float(np.hypot(p.torso_center.x, p.torso_center.y)))
    people = {}
    for pid, d in sorted(seen.items()):
        dist = np.array(d["distances"])
        people[str(pid)] = {
            "scans_present": d["scans_present"],
            "scans_torso_hit": d["scans_torso_hit"],
            "distance_m": {"min": round(float(dist.min()), 2), "mean": round(float(dist.mean()), 2),
                           "max": round(float(dist.max()), 2)},
            "median_torso_beams": float(np.median(d["torso_beams"])) if d["torso_beams"] else 0.0,
        }
    return {
        "scenario": sim_summary.scenario,
        "seed": sim_summary.seed,
        "duration_s": sim_summary.duration,
        "scans": len(rec.scans),
        "beams_per_scan": sim_summary.beams_per_scan,
        "valid_beam_fraction": round(float(valid.mean()), 4),
        "beams_by_class": {CLASS_NAMES.get(int(c), str(c)): int(n) for c, n in zip(*np.unique(all_labels, return_counts=True))},
        "trees": len(rec.world.trees),
        "objects": len(rec.world.objects),
        "people": people,
        "robot_path_m": round(float(np.sum(np.linalg.norm(np.diff(rec.pose_xyz[:, :2], axis=0), axis=1))), 2),
        "simulation_scans_per_s": round(len(rec.scans) / sim_seconds, 1),
        "read_scans_per_s": round(len(rec.scans) / rec.read_seconds, 1),
        "messages": sim_summary.counts,
    }


def _text(summary: dict, bag: Path, picture: Path) -> str:
    lines = [
        f"Pomona demo — {summary['scenario']}, seed {summary['seed']}, {summary['duration_s']:g} s simulated",
        f"  bag      {bag} ({bag.stat().st_size / 1e6:.1f} MB): {summary['scans']} scans × {summary['beams_per_scan']} beams; "
        f"{sum(summary['messages'].values())} messages on {len(summary['messages'])} topics",
        f"  speed    simulated {summary['simulation_scans_per_s']} scans/s, read back {summary['read_scans_per_s']} scans/s",
        f"  world    {summary['trees']} trees, {summary['objects']} objects; robot drove {summary['robot_path_m']} m",
        f"  beams    {100 * summary['valid_beam_fraction']:.1f}% valid; by class: "
        + ", ".join(f"{k} {v}" for k, v in summary["beams_by_class"].items()),
    ]
    for pid, p in summary["people"].items():
        role = "worker" if pid == str(WORKER_ID) else "other "
        d = p["distance_m"]
        lines.append(f"  {role} {pid}: torso hit in {p['scans_torso_hit']}/{p['scans_present']} scans "
                     f"(median {p['median_torso_beams']:g} beams), {d['min']}–{d['max']} m from the lidar (mean {d['mean']})")
    d = summary.get("detection")
    if d:
        lines.append(f"  detector shipped '{d['model']}' model: worker found in {d['worker_found_scans']}/{d['scans']} scans, "
                     f"{d['false_detections_per_scan']} false detections per scan")
    t = summary.get("tracking")
    if t:
        lines.append(f"  tracking {t['track_rows']} confirmed-track rows over {t['scans']} scans, {t['unique_tracks']} ids "
                     f"→ {t['tracks_csv']}; seed-002 view ({t['view_frames']} frames) → {t['view']}")
    k = summary.get("trunks")
    if k:
        lines.append(f"  trunks   {k['scenario']}: {k['trunks']} trunks detected, {k['true_positives']}/{k['trees']} true "
                     f"trunks within 5 cm → {k['csv']}; trunk map → {k['picture']}")
    f = summary.get("following")
    if f:
        ctr = f["correct_tracking_rate"]
        lines.append(f"  follow   {f['scenario']}: closed loop, correct tracking {'n/a' if ctr is None else f'{ctr:.2f}'}, "
                     f"{f['collisions']} collisions, {f['emergency_stops']} emergency stops → {f['json']}; "
                     f"trajectory → {f['picture']}")
    r = summary.get("rows")
    if r:
        dist, ang = r["mean_distance_error_m"], r["mean_angle_error_deg"]
        err = "n/a" if dist is None else f"{dist * 1000:.1f} mm, {ang:.3f}°"
        lines.append(f"  rows     {r['scenario']}: rolling lidar calibrated in {r['calibration_iterations']} iterations, "
                     f"{r['lines']} navigation lines (mean error {err}) → {r['csv']}; figure → {r['picture']}")
    lines.append(f"  picture  {picture}")
    return "\n".join(lines)


def _track(bag: Path, out_dir: Path) -> dict:
    """Track the people of the demo run (torso model, odometry frame) and render the seed-002 view as a GIF."""
    from pomona.tracking.outputs import TrackOutputs
    from pomona.tracking.pipeline import PeopleTracker
    from pomona.tracking.run import track_recording
    from pomona.viz.trackview import view_recording

    with TrackOutputs(out_dir / "tracks.csv", out_dir / "counts.csv", None) as outputs:
        s = track_recording(bag, PeopleTracker("torso"), outputs.write, odom_topic="/odom", progress=False)
    v = view_recording(bag, PeopleTracker("torso"), out_dir / "tracks.gif", odom_topic="/odom", fps=10, progress=False)
    return {"tracks_csv": str(out_dir / "tracks.csv"), "track_rows": outputs.rows, "scans": s["scans"],
            "unique_tracks": s["counts"]["unique"], "view": str(v["out"]), "view_frames": v["frames"]}


TRUNK_SCENARIO = "apple-i-trellis"


def _trunks(out_dir: Path, seed: int, duration: float = 16.0) -> dict:
    """Seed 003: simulate a side-scanning pass along an I-trellis row, detect its trunks and draw the trunk map."""
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario
    from pomona.trunks.evaluate import match_along_row, truth_along_row
    from pomona.trunks.pipeline import TrunkPipelineConfig, detect_recording
    from pomona.trunks.recording import read_truth_trees
    from pomona.viz.trunkmap import draw_trunk_map

    bag = out_dir / f"{TRUNK_SCENARIO}.mcap"
    scn = load_scenario(TRUNK_SCENARIO, overrides=["cameras=[]"])  # the lidar pipeline needs no images
    simulate(scn, seed, bag, duration=duration, overwrite=True)
    result, rows = detect_recording(bag, TrunkPipelineConfig(trellis="I"), pose_topic="/truth/pose")
    truth = read_truth_trees(bag)[:, 2:]
    scores = [match_along_row(result.along[result.trunks[:, 0] == r.row.index], truth_along_row(truth, r, near_face=False))
              for r in rows]  # an I trellis has one face
    picture = draw_trunk_map(rows, result, out_dir / "trunks.png", truth_xy=truth, scores=scores, near_face=False,
                             title=f"{TRUNK_SCENARIO}, seed {seed}: lidar-only trunk detection (exact poses)")
    with open(out_dir / "trunks.csv", "w") as fh:
        fh.write("row,x,y\n")
        fh.writelines(f"{int(r)},{x:.4f},{y:.4f}\n" for r, x, y in result.trunks)
    total = sum(scores[1:], scores[0]) if scores else None
    return {"scenario": TRUNK_SCENARIO, "trunks": int(len(result.trunks)), "trees": total.trees if total else 0,
            "true_positives": total.tp if total else 0, "csv": str(out_dir / "trunks.csv"), "picture": str(picture)}


def _following(out_dir: Path, seed: int, duration: float = 12.0) -> dict:
    """Seeds 000/001: the robot follows the worker closed loop in ``follow-yard``; report and trajectory plot."""
    from pomona.followsim.runner import run_follow
    from pomona.followsim.score import score_run
    from pomona.sim.scenario import load_scenario
    from pomona.viz.followplot import draw_follow_run

    run = run_follow(load_scenario(FOLLOW_SCENARIO), seed, duration=duration)
    report = score_run(run)
    (out_dir / "follow.json").write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
    picture = draw_follow_run(run, out_dir / "follow.png", report=report,
                              title=f"{FOLLOW_SCENARIO}, seed {seed}: closed-loop following (torso lidar at 1.1 m)")
    return {"scenario": FOLLOW_SCENARIO, "correct_tracking_rate": report["correct_tracking_rate"],
            "collisions": report["collisions"], "emergency_stops": report["emergency_stops"],
            "json": str(out_dir / "follow.json"), "picture": str(picture)}


ROWS_SCENARIO = "rows-centre"


def _rows(out_dir: Path, seed: int, duration: float = 17.5) -> dict:
    """Seed 004: calibrate the rolling lidar on one revolution in a room, then fit the navigation line of two roll
    sweeps along a row (0.5 m/s) and draw the last frame with its errors against the truth."""
    from pomona.config import load_config
    from pomona.rows.calibrate_run import calibrate_recording
    from pomona.rows.config import RowsConfig
    from pomona.rows.report import run_navline
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    room = out_dir / "rows-room.mcap"
    simulate(load_scenario("rows-room"), seed, room, overwrite=True)
    cal = calibrate_recording(room)
    (out_dir / "extrinsics.yaml").write_text(cal.yaml_text())
    bag = out_dir / f"{ROWS_SCENARIO}.mcap"
    simulate(load_scenario(ROWS_SCENARIO), seed, bag, duration=duration, overwrite=True)
    cfg = load_config(RowsConfig, out_dir / "extrinsics.yaml")
    summary = run_navline(bag, cfg, out=out_dir / "navlines.csv", figure=out_dir / "navline.png")
    ev = summary.evaluation.summary() if summary.evaluation is not None else {}
    return {"scenario": ROWS_SCENARIO, "frames": len(summary.run.results), "lines": summary.rows_written,
            "calibration_iterations": cal.result.iterations,
            "calibration_error": {k: round(v, 4) for k, v in (cal.errors() or {}).items()},
            "mean_distance_error_m": ev.get("all_mean_distance_error_m"), "mean_angle_error_deg": ev.get("all_mean_angle_error_deg"),
            "csv": str(out_dir / "navlines.csv"), "picture": str(out_dir / "navline.png")}


def run_demo(out_dir: str | Path, *, seed: int = 0, duration: float = 8.0,
             progress: Callable[[int, int], None] | None = None) -> DemoResult:
    """Run the demo into ``out_dir`` (created if missing) and return what it wrote."""
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario
    from pomona.viz.topdown import draw_scene

    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder ({exc.strerror})", path=out_dir) from None
    bag = out_dir / f"{SCENARIO}.mcap"
    t0 = time.perf_counter()
    sim_summary = simulate(load_scenario(SCENARIO), seed, bag, duration=duration, overwrite=True, progress=progress)
    sim_seconds = time.perf_counter() - t0
    rec = _read_back(bag)
    detections, det_summary = _detect(rec)
    picture = draw_scene(_scene(rec, detections=detections), out_dir / "topdown.png")
    summary = summarise(rec, sim_summary, sim_seconds)
    summary["detection"] = det_summary
    summary["tracking"] = _track(bag, out_dir)
    summary["trunks"] = _trunks(out_dir, seed)
    summary["following"] = _following(out_dir, seed)
    summary["rows"] = _rows(out_dir, seed)
    summary_json = out_dir / "summary.json"
    summary_json.write_text(json.dumps(summary, indent=2) + "\n")
    text = _text(summary, bag, picture)
    (out_dir / "summary.txt").write_text(text + "\n")
    return DemoResult(bag=bag, picture=picture, summary_json=summary_json, text=text, summary=summary)
