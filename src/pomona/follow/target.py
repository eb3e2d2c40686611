"""Which track is the worker: locking on, keeping the lock, and re-identification (seed 000 §1; seed 001 §2.2.3).

:class:`TargetLock` holds one of four statuses:

* ``none`` — nothing locked: lock on the given track id, or on the nearest
  confirmed track ahead of the laser within ``acquire_range`` (seed 000 follows
  the worker at 1–3 m) that has been detected at least ``acquire_min_hits`` times;
* ``locked`` — the target track is being updated; its signature teaches the
  verifier. Seed 001's trigger *sudden jump* (the track moved ``jump_distance``
  more than its motion predicted) starts a verification. For a lidar we add a
  *crossing* watch: while another person is within ``CROSSING_DISTANCE`` (where
  trackers swap ids) the verifier stops learning, and once they are apart the
  target track's next signatures are checked; a mismatch, or a jump during the
  crossing, starts a verification from where the target was going before it. The search
  then follows the target's course for up to 3 s: a look-alike defeats any
  signature, not the way the two walked. Tracks that have stayed within a torso's
  width of the target for a second, moving with it (:mod:`pomona.follow.fragments`:
  the worker's arms, the canopy she carries along), are pieces of her body, not crossers;
* ``lost`` — the target's track was deleted or not updated for ``lost_after_s``
  (*disappearance*). The robot stops; the lock never moves to another person
  silently: a track appearing near where the target should be (*reappearance*)
  is only a candidate;
* ``verifying`` — a candidate (the nearest person to the target's predicted
  position, once no one else — its own body's fragments aside — is within
  ``CROSSING_DISTANCE`` of it) is observed
  for ``samples`` scans and put to the :class:`~pomona.follow.verify.Verifier`:
  accepted → ``locked`` on it, rejected → ``lost``. A candidate within
  ``position_accept`` of where the target should be, or the only person within the
  search radius, is accepted unless its
  signature is far off (``position_veto`` × the verifier's limit), looks like a
  person (track score ≥ ``position_min_score``) and is not *static* (a track seen
  for 6 s that never moved 0.5 m: a trunk the detector takes for a torso): a lidar
  signature is weak evidence next to foliage, where the worker picks, and position is
  strong evidence a few seconds after a loss. The search radius grows at
  ``search_growth`` up to ``search_max`` (8 m); beyond 4 m only the verifier accepts; (that track is not offered
  again for 2 s). While verifying, the supervisor pauses (seed 001's re-identification state).

Positions are in the tracker's fixed frame; the prediction of a vanished target is
its last position moved by its last velocity for at most ``PREDICT_HORIZON_S`` (1 s),
``CROSSING_HORIZON_S`` (3 s) when it vanished in a crossing (people walk on through one).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pomona.follow.config import TargetConfig, VerifierConfig
from pomona.follow.fragments import BodyFragments
from pomona.follow.verify import LidarVerifier, Verifier
from pomona.tracking.track import Track

PREDICT_HORIZON_S = 1.0
REOFFER_NS = 2_000_000_000  # a rejected track is offered again after 2 s
STATIC_AGE_S, STATIC_MOVE = 6.0, 0.5  # a track this old that never moved this far is static (pickers stop 2–4 s)
STATIC_PENALTY = 2.0  # m added to a static track's distance when choosing a candidate
CROSSING_HORIZON_S = 3.0  # after a crossing, the target's course is extrapolated this long: people walk on through it
POSITION_RADIUS = 4.0  # beyond this from where the target should be, only the verifier can accept a candidate
CROSSING_DISTANCE = 0.8  # m between two people's centres: close enough for a tracker to swap them


@dataclass
class LockStatus:
    """What the lock says after a scan: status, the target track (fixed frame) if locked, and the trigger."""

    status: str
    target: Track | None = None
    candidate: Track | None = None
    trigger: str = ""
    events: list[str] = field(default_factory=list)


class TargetLock:
    """Target selection and re-identification with explicit state; one :meth:`update` per scan."""

    def __init__(self, cfg: TargetConfig | None = None, verifier: Verifier | None = None,
                 verifier_cfg: VerifierConfig | None = None) -> None:
        self.cfg = cfg or TargetConfig()
        self.verifier = verifier if verifier is not None else LidarVerifier(verifier_cfg)
        self.samples_needed = (verifier_cfg or VerifierConfig()).samples
        self.max_wait_ns = int((verifier_cfg or VerifierConfig()).max_wait_s * 1e9)
        self.same_factor = (verifier_cfg or VerifierConfig()).same_track_factor
        self.verifier_max = (verifier_cfg or VerifierConfig()).max_distance
        self.reset_all()

    def reset_all(self) -> None:
        """Forget everything, the target included (a new run)."""
        self.status = "none"
        self.target_id: int | None = None
        self.last_xy: np.ndarray | None = None
        self.last_vel = np.zeros(2)
        self.last_ns = 0
        self._forget_candidate()
        self.watching, self.watch_sigs = False, []
        self._before_crossing: tuple[np.ndarray, np.ndarray, int] | None = None
        self._alone = False
        self._first: dict[int, tuple[np.ndarray, int, float]] = {}
        self.fragments = BodyFragments()
        self.rejected: dict[int, int] = {}  # track id → when it was rejected (ns)

    def _forget_candidate(self) -> None:
        self.candidate_id: int | None = None
        self.candidate_sigs: list[np.ndarray] = []
        self.verify_since = 0
        self.trigger = ""

    def tracker_reset(self, stamp_ns: int) -> list[str]:
        """The tracker lost its ids (a clock jump): a locked target becomes lost, to be re-identified."""
        self.rejected.clear()
        self.fragments.reset()
        if self.status in ("locked", "verifying"):
            self.status = "lost"
            self._forget_candidate()
            return ["target lost: tracker reset"]
        return []

    def predicted(self, stamp_ns: int) -> np.ndarray | None:
        """Where the target should be now (fixed frame): last position + last velocity × min(dt, horizon)."""
        if self.last_xy is None:
            return None
        horizon = CROSSING_HORIZON_S if self.trigger == "crossing" else PREDICT_HORIZON_S
        dt = min(max((stamp_ns - self.last_ns) * 1e-9, 0.0), horizon)
        return self.last_xy + self.last_vel * dt

    def update(self, stamp_ns: int, tracks: list[Track], signatures: dict[int, np.ndarray],
               laser_pose: np.ndarray) -> LockStatus:
        """Advance the lock with this scan's confirmed tracks (fixed frame) and their signatures (by track id)."""
        by_id = {t.id: t for t in tracks}
        self._remember(stamp_ns, tracks)
        events: list[str] = []
        if self.status == "none":
            self._acquire(stamp_ns, tracks, signatures, laser_pose, events)
        elif self.status == "locked":
            self._keep(stamp_ns, by_id, tracks, signatures, events)
        if self.status == "lost":
            self._search(stamp_ns, tracks, events)
        if self.status == "verifying":
            self._verify(stamp_ns, by_id, tracks, signatures, events)
        target = by_id.get(self.target_id) if self.status == "locked" else None
        cand = by_id.get(self.candidate_id) if self.status == "verifying" else None
        return LockStatus(self.status, target, cand, self.trigger, events)

    def _remember(self, stamp_ns: int, tracks: list[Track]) -> None:
        """Where each live track was first seen and how far it has strayed since (static things are not people)."""
        seen = {}
        for t in tracks:
            first = self._first.get(t.id)
            if first is None:
                seen[t.id] = (t.position.copy(), stamp_ns, 0.0)
            else:
                seen[t.id] = (first[0], first[1], max(first[2], float(np.hypot(*(t.position - first[0])))))
        self._first = seen
        self.fragments.update(stamp_ns, tracks)

    def is_static(self, track: Track, stamp_ns: int) -> bool:
        """Seen for more than ``STATIC_AGE_S`` without ever moving ``STATIC_MOVE`` m: a tree or a post, not the worker."""
        first = self._first.get(track.id)
        return first is not None and (stamp_ns - first[1]) * 1e-9 > STATIC_AGE_S and first[2] < STATIC_MOVE

    # ------------------------------------------------------------------ none
    def _acquire(self, stamp_ns, tracks, signatures, laser_pose, events) -> None:
        cfg = self.cfg
        if cfg.target_id is not None:
            pick = next((t for t in tracks if t.id == cfg.target_id), None)
        else:
            c, s = np.cos(laser_pose[2]), np.sin(laser_pose[2])
            best, pick = np.inf, None
            for t in tracks:
                if t.misses or t.hits < cfg.acquire_min_hits:
                    continue
                dx, dy = t.x - laser_pose[0], t.y - laser_pose[1]
                fx, fy = c * dx + s * dy, -s * dx + c * dy
                r = float(np.hypot(fx, fy))
                if cfg.acquire_range[0] <= r <= cfg.acquire_range[1] and abs(np.arctan2(fy, fx)) <= np.radians(
                        cfg.acquire_half_angle_deg) and r < best:
                    best, pick = r, t
        if pick is not None:
            self._lock(pick, stamp_ns, signatures, events, f"locked on track {pick.id}")
            self.verifier_reset()

    def verifier_reset(self) -> None:
        """A new target: the verifier starts learning afresh."""
        reset = getattr(self.verifier, "reset", None)
        if reset is not None:
            reset()

    def _lock(self, t: Track, stamp_ns: int, signatures, events, why: str) -> None:
        self.status, self.target_id = "locked", t.id
        self.watching, self.watch_sigs = False, []
        self._before_crossing = (t.position.copy(), t.velocity.copy(), stamp_ns)
        self.last_xy, self.last_vel, self.last_ns = t.position.copy(), t.velocity.copy(), stamp_ns
        self._forget_candidate()
        events.append(why)

    # ------------------------------------------------------------------ locked
    def _keep(self, stamp_ns, by_id, tracks, signatures, events) -> None:
        t = by_id.get(self.target_id)
        if t is None:
            self._lose(events, f"target track {self.target_id} deleted")
            return
        if t.misses:
            if (stamp_ns - t.last_update_ns) * 1e-9 > self.cfg.lost_after_s:
                self._lose(events, f"target track {t.id} not seen for {(stamp_ns - t.last_update_ns) * 1e-9:.2f} s")
            return
        pred = self.predicted(stamp_ns)
        if pred is not None and np.hypot(*(t.position - pred)) > self.cfg.jump_distance:
            self._start_verify("jump", stamp_ns, events, f"target jumped {np.hypot(*(t.position - pred)):.2f} m")
            if self.watching:  # during a crossing the track may already be the other person's: search from before it
                self.last_xy, self.last_vel, self.last_ns = self._before_crossing
                self.watching, self.trigger = False, "crossing"
            return
        parts = self.fragments.of(t.id, stamp_ns)  # the worker's arms, the canopy she carries along: not a crosser
        crossing = any(o.id != t.id and o.id not in parts and not o.misses
                       and np.hypot(o.x - t.x, o.y - t.y) < CROSSING_DISTANCE for o in tracks)
        self.last_xy, self.last_vel, self.last_ns = t.position.copy(), t.velocity.copy(), stamp_ns
        sig = signatures.get(t.id)
        if crossing:  # someone close: a tracker may swap the two; stop learning and check the target afterwards
            if not self.watching:
                events.append(f"crossing: another person within {CROSSING_DISTANCE:g} m of the target; watching")
            self.watching, self.watch_sigs = True, []
            return
        if self.watching:
            if sig is not None:
                self.watch_sigs.append(sig)
            if len(self.watch_sigs) >= self.samples_needed:
                self.watching = False
                why = self._crossing_mismatch(t)
                if why:
                    self.rejected[t.id] = stamp_ns
                    self._start_verify("crossing", stamp_ns, events, f"after a crossing track {t.id} {why}")
                    self.last_xy, self.last_vel, self.last_ns = self._before_crossing  # where the target was going
                    return
                for w in self.watch_sigs:  # the target after all: what was seen meanwhile is the target's
                    self.verifier.learn(w)
            return
        self._before_crossing = (t.position.copy(), t.velocity.copy(), stamp_ns)
        if sig is not None:
            self.verifier.learn(sig)

    def _crossing_mismatch(self, t: Track) -> str:
        """Why the target track after a crossing is not the target ('' when it is): the verifier's rejection.

        (A heading test — a walker leaving a crossing turned by more than 60° has swapped — was tried and dropped:
        pickers turn that sharply whenever they step to a tree, and it broke more locks than it saved.)"""
        if self.verifier.ready():
            verdict = self.verifier.verify(self.watch_sigs, self.same_factor)
            if not verdict.accepted:
                return f"no longer looks like the target (distance {verdict.distance:.2f})"
        return ""

    def _lose(self, events, why: str) -> None:
        self.status = "lost"
        self._forget_candidate()
        self.trigger = "disappeared"
        events.append(f"target lost: {why}")

    def _start_verify(self, trigger: str, stamp_ns: int, events, why: str) -> None:
        self.status = "verifying"
        self.candidate_id, self.candidate_sigs, self.verify_since, self.trigger = None, [], stamp_ns, trigger
        events.append(f"re-identification ({trigger}): {why}")

    # ------------------------------------------------------------------ lost / verifying
    def _radius(self, stamp_ns: int) -> float:
        dt = max((stamp_ns - self.last_ns) * 1e-9, 0.0)
        return min(self.cfg.search_radius + self.cfg.search_growth * dt, self.cfg.search_max)

    def _nearest(self, stamp_ns: int, tracks: list[Track]) -> tuple[Track | None, bool]:
        """The updated track nearest the prediction within the search radius, and whether it is clear of others."""
        pred = self.predicted(stamp_ns)
        if pred is None:
            return None, False
        static = {t.id for t in tracks if self.is_static(t, stamp_ns)}
        # a rejected track is offered again after REOFFER_NS — a static one only once it moves
        live = [t for t in tracks if not t.misses and (t.id not in self.rejected or (
            t.id not in static and stamp_ns - self.rejected[t.id] >= REOFFER_NS))]
        if not live:
            return None, False
        d = np.array([np.hypot(t.x - pred[0], t.y - pred[1]) for t in live])
        moving = np.array([t.id not in static for t in live])  # trunks taken for people come after people
        i = int(np.argmin(np.where(moving, d, d + STATIC_PENALTY)))
        if d[i] > self._radius(stamp_ns):
            return None, False
        best = live[i]
        parts = self.fragments.of(best.id, stamp_ns)  # pieces of the candidate's own body are not other people
        clear = all(np.hypot(o.x - best.x, o.y - best.y) >= CROSSING_DISTANCE for o in tracks
                    if o.id != best.id and o.id not in parts)
        # the only (moving) person in the search area, as far as position can tell (POSITION_RADIUS): fragments count
        # here — which of two tracks side by side is the worker is the verifier's to say, not position's
        self._alone = d[i] <= POSITION_RADIUS and int(
            np.count_nonzero(moving & (d <= min(self._radius(stamp_ns), POSITION_RADIUS)))) == 1
        return best, clear

    def _search(self, stamp_ns, tracks, events) -> None:
        best, clear = self._nearest(stamp_ns, tracks)
        if best is not None and clear:
            self._start_verify("reappeared", stamp_ns, events, f"track {best.id} near the target's last position")

    def _verify(self, stamp_ns, by_id, tracks, signatures, events) -> None:
        best, clear = self._nearest(stamp_ns, tracks)
        if best is None or not clear:  # wait until one person stands clear near where the target should be
            self.candidate_sigs = []
            if stamp_ns - self.verify_since > self.max_wait_ns and self.status == "verifying":
                self._lose(events, "no clear candidate to re-identify")
            return
        if best.id != self.candidate_id:
            self.candidate_id, self.candidate_sigs = best.id, []
        sig = signatures.get(best.id)
        if sig is not None:
            self.candidate_sigs.append(sig)
        if len(self.candidate_sigs) < self.samples_needed:
            if stamp_ns - self.verify_since > self.max_wait_ns:
                self._lose(events, f"track {best.id} could not be observed")
            return
        pred = self.predicted(stamp_ns)
        near = pred is not None and float(np.hypot(best.x - pred[0], best.y - pred[1])) <= self.cfg.position_accept
        # where the target should be, or the only person where it can be — and looking like a person
        where = (near or self._alone) and best.score >= self.cfg.position_min_score and not self.is_static(best, stamp_ns)
        if self.verifier.ready():
            same = best.id == self.target_id  # the tracker itself kept the id: more lenient
            verdict = self.verifier.verify(self.candidate_sigs, self.same_factor if same else 1.0)
            ok, why = verdict.accepted, f"distance {verdict.distance:.2f}"
            if not ok and where and verdict.distance <= self.cfg.position_veto * self.verifier_max:
                ok, why = True, f"where the target should be; distance {verdict.distance:.2f}"
        else:  # too little of the target seen to judge: its own track, or one where it should be
            ok = best.id == self.target_id or where
            why = "verifier not ready; " + ("same track" if best.id == self.target_id else
                                            "where the target should be" if where else "another track")
        if ok:
            self._lock(best, stamp_ns, signatures, events, f"re-identified track {best.id} ({why})")
        else:
            self.rejected[best.id] = stamp_ns
            self._lose(events, f"track {best.id} is not the target ({why})")
