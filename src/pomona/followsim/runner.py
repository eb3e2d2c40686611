"""Closed-loop following in the simulator: the robot drives on the supervisor's commands (issue 5).

One run: a scenario with ``robot.mode: external``; a scripted worker (walker
``target_walker``) and the rest of its world. Each lidar scan is cast from the
robot's true trajectory, handed (through an optional *fault filter*) to a
:class:`~pomona.follow.follower.Follower` with the wheel-odometry pose of the
laser, and the follower's command drives the simulated differential-drive base
(its latency and limits). Between scans a timer calls
:meth:`~pomona.follow.follower.Follower.tick` at ``tick_hz`` (the stale-input rule).

The run keeps, per scan, the follower's output and the truth needed to score it
(:mod:`pomona.followsim.score`), and per tick the command and the true clearances
(collisions, minimum robot–person distance). With ``out`` it also writes an MCAP:
the scan, odometry and ground truth of :mod:`pomona.sim.recorder` plus
``/cmd_vel`` (``geometry_msgs/Twist``), ``/follow/state`` (``std_msgs/String``, the
state per scan) and ``/follow/target`` (``geometry_msgs/PointStamped``, the locked
target in the laser frame, only when there is one).

This module imports both :mod:`pomona.sim` and :mod:`pomona.follow`: it is test
and benchmark machinery above the pipelines, which never import the simulator.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pomona.errors import ConfigError
from pomona.follow import Follower, FollowConfig, FollowStep
from pomona.followsim.clearance import Clearance, clearances, trunk_table
from pomona.geometry import rect_distance, se2_compose
from pomona.followsim.mcap import kept_bag
from pomona.sim import labels
from pomona.sim.recorder import Simulation
from pomona.sim.scenario import Scenario
from pomona.tracking.pipeline import PeopleTrackerConfig
from pomona.types import LaserScan

#: the truth's obstacle zone is this much smaller than the follower's (m): beams on its edge are noise's to decide
HAZARD_TOLERANCE = 0.05

#: ``filter(i, t, scan, pose) -> (scan or None, pose)``: what the follower sees of scan ``i``.
ScanFilter = Callable[[int, float, LaserScan, np.ndarray], tuple[LaserScan | None, np.ndarray]]
#: ``factory(sim) -> (follower, before_scan(t) or None, close() or None)``: a follower other than the lidar one.
FollowerFactory = Callable[[Simulation], tuple]


@dataclass
class FrameLog:
    """Per scan: the follower's output and the truth (laser frame at the scan's first beam)."""

    t: list[float] = field(default_factory=list)
    delivered: list[bool] = field(default_factory=list)
    state: list[str] = field(default_factory=list)
    output_xy: list[np.ndarray] = field(default_factory=list)  # NaN: no target
    target_xy: list[np.ndarray] = field(default_factory=list)  # NaN: target absent
    target_visible: list[bool] = field(default_factory=list)
    others_xy: list[np.ndarray] = field(default_factory=list)
    emergency_justified: list[bool] = field(default_factory=list)  # an object other than the target within 1.3 m
    hazard: list[bool] = field(default_factory=list)  # truth: something other than the target clearly within 1 m ahead
    output_map: list[np.ndarray] = field(default_factory=list)  # the reported target in map (true sensor pose; NaN: none)


@dataclass
class TickLog:
    """Per control tick: time, the command sent, the base's true speed and the clearances."""

    t: list[float] = field(default_factory=list)
    v: list[float] = field(default_factory=list)
    w: list[float] = field(default_factory=list)
    true_v: list[float] = field(default_factory=list)
    true_w: list[float] = field(default_factory=list)
    clearance: list[Clearance] = field(default_factory=list)
    last_delivery: list[float] = field(default_factory=list)  # time of the last scan the follower received
    robot_pose: list[tuple[float, float, float]] = field(default_factory=list)  # true base x, y, yaw in map
    worker_xy: list[tuple[float, float]] = field(default_factory=list)  # true worker position in map (NaN: absent)


@dataclass
class FollowRun:
    """Everything one closed-loop run produced."""

    scenario: str
    seed: int
    duration: float
    target_walker: int
    frames: FrameLog
    ticks: TickLog
    steps: list[FollowStep]
    transitions: list
    decision_s: list[float]
    path: Path | None = None
    trees_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # trunk positions (map), for plots


def _visible(raw, walker_id: int, min_beams: int) -> bool:
    return int(np.count_nonzero((raw.label == labels.PERSON) & (raw.object_id == walker_id))) >= min_beams


def _zone_hit(sim: Simulation, raw, cfg: FollowConfig, target_id: int, extra: float, sides: bool = False) -> bool:
    """Truth: beams ending on anything but the ground and the target within ``distance + extra`` of the front
    (``sides``: or within ``side_clearance + extra`` of the footprint)."""
    p = sim.profile
    ang = p.angle_min + np.arange(p.n_beams) * p.angle_increment
    r = raw.true_range
    ok = np.isfinite(r) & (raw.label != labels.GROUND) & (raw.label != labels.NONE) & (raw.label != labels.ROBOT)
    ok &= ~((raw.label == labels.PERSON) & (raw.object_id == target_id))
    if not ok.any():
        return False
    x, y = r[ok] * np.cos(ang[ok]), r[ok] * np.sin(ang[ok])
    ahead = x - cfg.front_offset
    half = cfg.half_width + cfg.obstacles.lateral_margin + min(extra, 0.0)
    inside = (ahead >= 0) & (ahead <= cfg.obstacles.distance + extra) & (np.abs(y) <= half)
    if sides:  # or beside the robot, within the side clearance (+ extra) of its footprint
        gap = rect_distance(np.column_stack((x, y)), cfg.front_offset, cfg.half_width)
        inside |= gap < cfg.obstacles.side_clearance + max(extra, 0.0)
    return int(np.count_nonzero(inside)) >= cfg.obstacles.min_points


def run_follow(scn: Scenario, seed: int, *, duration: float | None = None, model="torso",
               config: FollowConfig | None = None, tracker_config: PeopleTrackerConfig | None = None,
               target_walker: int = 0, scan_filter: ScanFilter | None = None, tick_hz: float = 50.0,
               out: str | Path | None = None, overwrite: bool = False, min_visible_beams: int = 3,
               progress: Callable[[int, int], None] | None = None,
               follower_factory: FollowerFactory | None = None) -> FollowRun:
    """Run ``scn`` closed loop with a :class:`Follower` driving the robot; see the module docstring.

    ``follower_factory(sim) -> (follower, before_scan, close)`` replaces the lidar follower (e.g. the lidar +
    camera :class:`~pomona.follow.rgbd.fused.FusedFollower`); ``before_scan(t)`` runs before each scan at ``t``
    (it renders the camera frames due) and ``close()`` at the end.
    """
    import time

    if scn.robot.mode != "external":
        raise ConfigError(f"scenario {scn.name!r}: closed-loop following needs robot.mode 'external', "
                          f"not {scn.robot.mode!r}")
    if not any(w.id == target_walker for w in scn.walkers):
        raise ConfigError(f"scenario {scn.name!r} has no walker with id {target_walker} to follow")
    cfg = config or FollowConfig()
    sim = Simulation(scn, seed, duration)
    before_scan = close_extra = None
    if follower_factory is None:
        follower = Follower(model, cfg, tracker_config)
    else:
        follower, before_scan, close_extra = follower_factory(sim)
    trunks = trunk_table(sim.world)  # static for the run
    frames, ticks, steps, decision = FrameLog(), TickLog(), [], []
    ns0 = int(scn.start_time_s) * 1_000_000_000
    tick_dt = 1.0 / tick_hz
    n_tick, last_delivery = 0, -np.inf
    try:
        with kept_bag(sim, out, overwrite) as bag:
            for i, t0 in enumerate(sim.scan_times):
                t_arrive = float(t0) + sim.lidar.scan_duration
                # the timer between scans (a tick at a scan's arrival comes after it)
                n_tick = run_ticks(sim, follower, ticks, bag, n_tick, tick_dt, t_arrive, ns0, last_delivery,
                                   target_walker, trunks)
                if before_scan is not None:
                    before_scan(float(t0))
                raw = sim.cast_scan(float(t0))
                scan = sim.laser_scan(raw, float(t0))
                pose = _odom_laser_pose(sim, float(t0))
                seen, seen_pose = (scan, pose) if scan_filter is None else scan_filter(i, float(t0), scan, pose)
                people = sim.people_truth(float(t0), raw)
                step = None
                if seen is not None:
                    c0 = time.process_time()
                    step = follower.on_scan(seen, seen_pose, ns0 + int(round(t_arrive * 1e9)))
                    decision.append(time.process_time() - c0)
                    steps.append(step)
                    last_delivery = t_arrive
                    sim.traj.command = (step.command.v, step.command.w)
                _log_frame(sim, frames, raw, people, step, float(t0), target_walker, cfg, min_visible_beams)
                if bag is not None:
                    bag.scan(scan, raw, people, step, t0=float(t0), t_arrive=t_arrive)
                if progress is not None:
                    progress(i + 1, len(sim.scan_times))
    finally:
        sim.lidar.close()
        if close_extra is not None:
            close_extra()
    return FollowRun(scn.name, int(seed), sim.duration, target_walker, frames, ticks, steps,
                     list(follower.supervisor.transitions), decision, None if out is None else Path(out), trunks[0])


def _odom_laser_pose(sim: Simulation, t: float) -> np.ndarray:
    """The laser's planar pose in ``odom`` at ``t`` from the wheel odometry (what a real robot would have)."""
    tr = sim.traj
    k = int(np.clip(np.searchsorted(tr.t, t), 0, tr.n - 1))
    return se2_compose(tr.odom_xyyaw[k], np.array([sim.mount_t[0], sim.mount_t[1], 0.0]))


def run_ticks(sim, follower, ticks: TickLog, bag, n_tick: int, tick_dt: float, until_s: float, ns0: int,
              last_delivery: float, target_walker: int, trunks) -> int:
    """The control timer up to ``until_s``: each tick's command drives the simulated base and is logged (and
    written to ``bag``); returns the next tick's number. Shared by the lidar and the camera runners."""
    while n_tick * tick_dt < until_s - 1e-9:
        t_tick = n_tick * tick_dt
        cmd = follower.tick(ns0 + int(round(t_tick * 1e9)))
        sim.traj.command = (cmd.v, cmd.w)
        sim.traj.advance_to(t_tick + tick_dt)
        _log_tick(sim, ticks, t_tick, cmd, last_delivery, target_walker, trunks)
        if bag is not None:
            bag.tick(t_tick, cmd)
        n_tick += 1
    return n_tick


def _log_tick(sim, ticks: TickLog, t: float, cmd, last_delivery: float, target_walker: int, trunks) -> None:
    tr = sim.traj
    k = tr.n - 1
    ticks.t.append(t)
    ticks.v.append(cmd.v)
    ticks.w.append(cmd.w)
    ticks.true_v.append(float(tr.v[k]))
    ticks.true_w.append(float(tr.w[k]))
    ticks.last_delivery.append(last_delivery)
    st = tr.base.state
    ticks.robot_pose.append((st.x, st.y, st.yaw))
    w = next(w for w in sim.world.walkers if w.id == target_walker)
    here = bool(w.script.present(float(tr.t[k])))
    ticks.worker_xy.append(tuple(np.asarray(w.script.position(float(tr.t[k])), float).reshape(2)) if here
                           else (np.nan, np.nan))
    ticks.clearance.append(clearances(sim.world, float(tr.t[k]), (st.x, st.y, st.yaw), sim.scn.robot.size,
                                      target_walker, trunks))


def _log_frame(sim, frames: FrameLog, raw, people: list[dict], step: FollowStep | None, t0: float,
               target_walker: int, cfg: FollowConfig, min_beams: int) -> None:
    frames.t.append(t0)
    frames.delivered.append(step is not None)
    frames.state.append("" if step is None else step.state.value)
    out = np.full(2, np.nan) if step is None or step.target_xy is None else np.asarray(step.target_xy, float)
    frames.output_xy.append(out)
    spos, srot = sim.sensor_pose(np.array([t0]))
    frames.output_map.append((spos[0] + srot[0] @ np.array([out[0], out[1], 0.0]))[:2] if np.isfinite(out).all()
                             else np.full(2, np.nan))
    tgt = next((q for q in people if q["id"] == target_walker), None)
    frames.target_xy.append(np.full(2, np.nan) if tgt is None else np.asarray(tgt["centre_laser"][:2], float))
    frames.target_visible.append(tgt is not None and _visible(raw, target_walker, min_beams))
    others = [q["centre_laser"][:2] for q in people if q["id"] != target_walker]
    frames.others_xy.append(np.array(others, float).reshape(-1, 2))
    frames.hazard.append(_zone_hit(sim, raw, cfg, target_walker, -HAZARD_TOLERANCE))
    frames.emergency_justified.append(_zone_hit(sim, raw, cfg, target_walker, 0.3, sides=True))
