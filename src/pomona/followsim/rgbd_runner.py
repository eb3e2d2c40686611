"""Closed-loop RGB-D following in the simulator: the robot drives on the camera follower's commands (issue 9).

The same loop as the lidar runner (:mod:`pomona.followsim.runner`) with a camera in
place of the lidar: each frame of the scenario's camera (``camera`` unless named)
is rendered by MuJoCo at the robot's true pose — colour, depth with RealSense-like
noise (:mod:`pomona.sim.depth_noise`) —, handed to an
:class:`~pomona.follow.rgbd.follower.RgbdFollower` with the wheel-odometry pose of
``base_link``, and its command drives the simulated base; a 50 Hz timer calls
:meth:`~pomona.follow.rgbd.follower.RgbdFollower.tick` between frames.

The worker's box in the first frame where it is visible starts the lock (seed 001
§2.2.1: "the initial frame is manually annotated") unless ``init="detect"``. The
truth per frame comes from the camera's segmentation (:mod:`pomona.sim.camera_truth`):
the target is *visible* when at least ``min_visible_fraction`` of its body is in
view; positions (output, target, others) are in ``base_link`` at the frame time,
so :func:`pomona.followsim.score.score_run` scores the run unchanged (CT/CL/WT/WL,
localisation error, collisions, emergency stops). The emergency stops' truth is
taken from the scenario's lidar (cast, not used by the follower). With ``out`` the run
is also written as an MCAP (:class:`~pomona.followsim.mcap.FollowBag`): the frames as
rendered, odometry, TF, commands and states — a recording ``pomona follow replay
--sensor rgbd`` and ``pomona ros follow-rgbd`` read.

Like the lidar runner, it imports both the simulator and the pipelines: test and
benchmark machinery, never imported by a pipeline.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pomona.errors import ConfigError
from pomona.follow.rgbd.camera import CameraModel
from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.follower import RgbdFollower
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.followsim.clearance import trunk_table
from pomona.followsim.mcap import kept_bag
from pomona.followsim.runner import HAZARD_TOLERANCE, FollowRun, FrameLog, TickLog, _zone_hit, run_ticks
from pomona.sim.camera import CameraConfig, CameraRenderer, intrinsics
from pomona.sim.camera_truth import CameraTruth
from pomona.sim.recorder import Simulation
from pomona.sim.scenario import Scenario

#: ``filter(i, t, frame) -> frame or None``: what the follower sees of frame ``i`` (fault injection).
FrameFilter = Callable[[int, float, RgbdFrame], RgbdFrame | None]


def sim_camera_model(cam: CameraConfig) -> CameraModel:
    """The pipeline's :class:`CameraModel` of a simulated camera (same intrinsics and mount)."""
    return CameraModel.from_K(intrinsics(cam), cam.width, cam.height, cam.xyz, cam.rpy_deg)


def scenario_camera(scn: Scenario, name: str | None = None) -> CameraConfig:
    """The scenario's camera called ``name`` (default: the first)."""
    if not scn.cameras:
        raise ConfigError(f"scenario {scn.name!r} has no camera: RGB-D following needs one (scenario 'cameras:')")
    if name is None:
        return scn.cameras[0]
    for cam in scn.cameras:
        if cam.name == name:
            return cam
    raise ConfigError(f"scenario {scn.name!r} has no camera {name!r} (it has {[c.name for c in scn.cameras]})")


def run_follow_rgbd(scn: Scenario, seed: int, *, duration: float | None = None, config: RgbdFollowConfig | None = None,
                    target_walker: int = 0, camera: str | None = None, init: str = "truth", tick_hz: float = 50.0,
                    frame_latency: float = 0.03, frame_filter: FrameFilter | None = None,
                    min_visible_fraction: float = 0.25, follower_kwargs: dict | None = None,
                    progress: Callable[[int, int], None] | None = None, out: str | Path | None = None,
                    overwrite: bool = False) -> FollowRun:
    """Run ``scn`` closed loop with an :class:`RgbdFollower` driving the robot; see the module docstring."""
    if scn.robot.mode != "external":
        raise ConfigError(f"scenario {scn.name!r}: closed-loop following needs robot.mode 'external', "
                          f"not {scn.robot.mode!r}")
    if not any(w.id == target_walker for w in scn.walkers):
        raise ConfigError(f"scenario {scn.name!r} has no walker with id {target_walker} to follow")
    if init not in ("truth", "detect"):
        raise ConfigError(f"init must be 'truth' (the first frame annotated, as seed 001) or 'detect', not {init!r}")
    cfg = (config or RgbdFollowConfig()).model_copy(deep=True)  # init="detect" changes it: not the caller's
    cam = scenario_camera(scn, camera)
    sim = Simulation(scn, seed, duration)
    model = sim_camera_model(cam)
    if init == "detect":
        cfg.lock.acquire = True
    follower = RgbdFollower(model, cfg, **(follower_kwargs or {}))
    trunks = trunk_table(sim.world)
    frames, ticks, steps, decision = FrameLog(), TickLog(), [], []
    ns0 = int(scn.start_time_s) * 1_000_000_000
    tick_dt = 1.0 / tick_hz
    period = 1.0 / cam.rate_hz
    times = np.arange(int(np.floor(sim.duration / period + 1e-9)) + 1) * period
    times = times[times + frame_latency <= sim.duration]
    n_tick, last_delivery, started = 0, -np.inf, init == "detect"
    renderer = CameraRenderer(sim.world, cam, seed=sim.seed)
    truth = CameraTruth(sim.world, cam)
    try:
        with kept_bag(sim, out, overwrite, camera=cam) as bag:
            for i, t0 in enumerate(times):
                t_arrive = float(t0) + frame_latency
                n_tick = run_ticks(sim, follower, ticks, bag, n_tick, tick_dt, t_arrive, ns0, last_delivery,
                                   target_walker, trunks)
                sim.pose_world(float(t0))
                rgb, depth = renderer.render()
                people = truth.people()
                frame = RgbdFrame(ns0 + int(round(float(t0) * 1e9)), rgb, depth)
                seen = frame if frame_filter is None else frame_filter(i, float(t0), frame)
                tgt = next((p for p in people if p.id == target_walker), None)
                if not started and seen is not None and tgt is not None and tgt.visible_box is not None \
                        and tgt.visible_fraction >= max(min_visible_fraction, 0.8):  # annotate a clear first view
                    follower.start(seen, tgt.visible_box)
                    started = True
                step = None
                if seen is not None:
                    c0 = time.process_time()
                    rstep = follower.on_frame(seen, _odom_base_pose(sim, float(t0)), ns0 + int(round(t_arrive * 1e9)))
                    decision.append(time.process_time() - c0)
                    step = rstep.step
                    steps.append(step)
                    last_delivery = t_arrive
                    sim.traj.command = (step.command.v, step.command.w)
                _log_frame(sim, frames, people, step, float(t0), target_walker, cfg, min_visible_fraction)
                if bag is not None:
                    bag.camera_frame(frame.stamp_ns, rgb, depth, step, t_arrive=t_arrive)
                if progress is not None:
                    progress(i + 1, len(times))
    finally:
        renderer.close()
        truth.close()
        sim.lidar.close()
    return FollowRun(scn.name, int(seed), sim.duration, target_walker, frames, ticks, steps,
                     list(follower.supervisor.transitions), decision, None, trunks[0])


def _odom_base_pose(sim: Simulation, t: float) -> np.ndarray:
    """``base_link``'s planar pose in ``odom`` at ``t`` from the wheel odometry."""
    tr = sim.traj
    k = int(np.clip(np.searchsorted(tr.t, t), 0, tr.n - 1))
    return np.asarray(tr.odom_xyyaw[k], float)


def _log_frame(sim: Simulation, frames: FrameLog, people, step, t0: float, target_walker: int,
               cfg: RgbdFollowConfig, min_fraction: float) -> None:
    """One frame's output and truth, all in ``base_link`` (x, y) at ``t0``."""
    frames.t.append(t0)
    frames.delivered.append(step is not None)
    frames.state.append("" if step is None else step.state.value)
    out = np.full(2, np.nan) if step is None or step.target_xy is None else np.asarray(step.target_xy, float)
    frames.output_xy.append(out)
    bpos, brot = sim.traj.pose_at(np.array([t0]))
    frames.output_map.append((bpos[0] + brot[0] @ np.array([out[0], out[1], 0.0]))[:2] if np.isfinite(out).all()
                             else np.full(2, np.nan))
    tgt = next((p for p in people if p.id == target_walker), None)
    frames.target_xy.append(np.asarray(tgt.centre_base[:2], float) if tgt is not None
                            else _walker_base_xy(sim, target_walker, t0, bpos[0], brot[0]))
    frames.target_visible.append(tgt is not None and tgt.visible_fraction >= min_fraction)
    others = [_walker_base_xy(sim, w.id, t0, bpos[0], brot[0]) for w in sim.world.walkers if w.id != target_walker]
    others = [o for o in others if np.isfinite(o).all()]
    frames.others_xy.append(np.array(others, float).reshape(-1, 2))
    raw = sim.cast_scan(t0)  # the truth of the emergency stops: what a lidar would have seen
    # _zone_hit measures from the laser; the camera path's front_offset is from base_link
    fc = cfg.follow.model_copy(update={"front_offset": cfg.follow.front_offset - float(sim.scn.lidar.xyz[0])})
    frames.hazard.append(_zone_hit(sim, raw, fc, target_walker, -HAZARD_TOLERANCE))
    frames.emergency_justified.append(_zone_hit(sim, raw, fc, target_walker, 0.3, sides=True))


def _walker_base_xy(sim: Simulation, walker_id: int, t: float, bpos: np.ndarray, brot: np.ndarray) -> np.ndarray:
    """A walker's true torso centre in ``base_link`` (x, y) at ``t`` (NaN when absent)."""
    w = next(w for w in sim.world.walkers if w.id == walker_id)
    if not bool(w.script.present(t)):
        return np.full(2, np.nan)
    xy = np.asarray(w.script.position(t), float).reshape(2)
    rel = brot.T @ (np.array([xy[0], xy[1], bpos[2]]) - bpos)
    return rel[:2]
