"""Scoring a closed-loop following run: issue 5's report (seed 001 §3.2.2–§3.2.4 metrics).

* the CT / CL / WT / WL fractions, correct-tracking rate while the target is visible
  and the localisation error (:mod:`pomona.metrics.following`); the target is
  *visible* when at least ``min_visible_beams`` beams of the scan hit its body;
* the minimum distance between the robot's footprint and any person, and
  collisions (a collision is an episode of overlap with a person, an obstacle or a
  trunk, counted once however long it lasts), and how many began while the robot moved
  (``collisions_while_moving``: a scripted walker walking into a standing robot is not the robot's doing);
* emergency stops, each *justified* when the truth shows something other than the
  target within 1.3 m of the front in the robot's corridor, or within 0.6 m of its
  sides (the side clearance + 0.3 m), at that scan;
* the following distance (true distance from the front edge to the target) while
  the supervisor is in ``follow``; the share of scans in each supervisor state;
* the supervisor's decision time per scan (CPU s of :meth:`Follower.on_scan`).
"""

from __future__ import annotations

import numpy as np

from pomona.follow import FollowConfig, State
from pomona.followsim.runner import FollowRun
from pomona.metrics.following import distance_stats, score_following


def _episodes(flags: list[bool]) -> int:
    """Number of runs of True in ``flags``."""
    f = np.asarray(flags, bool)
    return int(np.count_nonzero(f[1:] & ~f[:-1]) + (1 if f.size and f[0] else 0))


def score_run(run: FollowRun, config: FollowConfig | None = None, gate: float = 0.5) -> dict:
    """The report of one run as a JSON-ready dict (keys ``correct_tracking_rate``, ``collisions``, ``ct`` … among them)."""
    cfg = config or FollowConfig()
    fr, tk = run.frames, run.ticks
    sc = score_following(np.array(fr.output_xy).reshape(-1, 2), np.array(fr.target_xy).reshape(-1, 2),
                         np.array(fr.target_visible, bool), fr.others_xy, gate)
    kinds = ("target", "other_person", "obstacle", "trunk")
    coll = {k: _episodes([c.collision == k for c in tk.clearance]) for k in kinds}
    # a collision episode counts as the robot's when the base was moving as it began (a scripted walker that walks
    # into a standing robot cannot be avoided by stopping)
    hit = np.array([bool(c.collision) for c in tk.clearance], bool)
    starts = np.flatnonzero(hit & ~np.r_[False, hit[:-1]]) if hit.size else np.zeros(0, int)
    moving = sum(1 for i in starts if abs(tk.true_v[i]) > 0.05 or abs(tk.true_w[i]) > 0.05)
    person = np.array([c.person for c in tk.clearance]) if tk.clearance else np.zeros(0)
    states = np.array(fr.state)
    emerg = [i for i in range(len(states)) if states[i] == State.EMERGENCY_STOP.value
             and (i == 0 or states[i - 1] != State.EMERGENCY_STOP.value)]
    justified = sum(bool(fr.emergency_justified[i]) for i in emerg)
    following = states == State.FOLLOW.value
    tgt = np.array(fr.target_xy).reshape(-1, 2)
    dist = np.hypot(tgt[:, 0], tgt[:, 1]) - cfg.front_offset
    delivered = max(int(np.count_nonzero(np.array(fr.delivered, bool))), 1)
    dec = np.array(run.decision_s) * 1e3
    report = {
        "scenario": run.scenario, "seed": run.seed, "duration_s": run.duration, "frames": sc.frames,
        **{k: v for k, v in sc.to_dict().items() if k != "frames"},
        "collisions": int(sum(coll.values())), "collisions_by_kind": coll, "collisions_while_moving": int(moving),
        "min_person_distance_m": None if not person.size or not np.isfinite(person.min()) else float(person.min()),
        "emergency_stops": len(emerg), "emergency_stops_justified": int(justified),
        "following_distance_m": distance_stats(dist[following]),
        "states": {s.value: float(np.count_nonzero(states == s.value)) / delivered for s in State},
        "transitions": len(run.transitions),
        "decision_ms": {"mean": float(dec.mean()) if dec.size else None,
                        "p95": float(np.percentile(dec, 95)) if dec.size else None},
    }
    return report
