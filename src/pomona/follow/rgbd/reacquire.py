"""Finding the worker: acquisition and re-acquisition for :class:`~pomona.follow.rgbd.lock.RgbdLock` (seed 001 §2.2.3, §2.3.2).

Seed 001 §2.3.2: when the match fails, "target matching continues until the correct
following target is relocked". While the lock is ``none`` or ``lost``, each frame's
person detections (with a valid masked depth) are the candidates:

* ``none`` — with ``lock.acquire``, the nearest person 1–3 m ahead (seed 000's range);
  with a gallery and a named worker, only one the gallery identifies as that worker;
* ``lost`` — each candidate passing the keypoint check is embedded and verified, more
  leniently (``near_factor``) where the target should be — the prediction ± a radius
  growing with the time since the loss, and not clearly nearer the robot than that
  (what stands in front is what hid the target). ``reid.samples`` accepted frames in a
  row at one place restart the tracker. Without an appearance model (ReID off, or none
  learned yet) the detection nearest the prediction is taken — with ReID on only within
  ``blind_relock_s`` of the loss.

This mixin holds no state of its own: it reads and writes the lock's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pomona.follow.rgbd.frame import RgbdFrame

if TYPE_CHECKING:
    from pomona.follow.rgbd.lock import RgbdLockStatus


class Reacquire:
    """The acquisition and re-acquisition methods of :class:`~pomona.follow.rgbd.lock.RgbdLock`."""

    def detections(self, frame: RgbdFrame) -> list:
        """The detector's person boxes of ``frame``, run once per frame (the follower's bystander watch reuses them)."""
        if self.detector is None:
            return []
        cached = self._detected
        if cached is None or cached[0] != frame.stamp_ns:
            cached = (frame.stamp_ns, self.detector.detect(frame.rgb, frame.depth))
            self._detected = cached
        return cached[1]

    def _candidates(self, frame: RgbdFrame, base_pose: np.ndarray):
        """The detector's person boxes with a valid depth: ``[(box, p_base, p_fixed)]``."""
        out = []
        for det in self.detections(frame):
            box = det.box.clip(frame.shape[1], frame.shape[0])
            if box is None or min(box.w, box.h) < self.cfg.lock.min_candidate_px:
                continue
            est, p, pf = self._observe(frame, box, base_pose)
            if pf is not None:
                out.append((box, p, pf))
        return out

    def _acquire(self, frame: RgbdFrame, base_pose: np.ndarray, events: list[str]) -> RgbdLockStatus:
        """Lock on the nearest person 1–3 m ahead (with a gallery: one identified as the named worker)."""
        lc = self.cfg.lock
        if not lc.acquire:
            return self._status(None, None, None, None, 0.0, events=events)
        front = self.cfg.follow.front_offset
        best = None
        for box, p, pf in self._candidates(frame, base_pose):
            d = float(np.hypot(p[0], p[1]))
            ahead = abs(np.degrees(np.arctan2(p[1], p[0]))) <= self.cfg.follow.target.acquire_half_angle_deg
            lo, hi = self.cfg.follow.target.acquire_range
            if not (ahead and lo <= d - front <= hi):  # seed 000: the worker is followed 1–3 m ahead
                continue
            if self._gallery_mode():
                emb = self._embed_checked(frame, box)
                if emb is None or not self.verifier.verify([emb]).accepted:
                    continue
            if best is None or d < best[0]:
                best = (d, box, p, pf)
        if best is None:
            return self._status(None, None, None, None, 0.0, events=events)
        _, box, p, pf = best
        if not self._init_tracker(frame.rgb, box):
            return self._status(None, None, None, None, 0.0, events=events)
        self._forget_appearance()
        self._last_depth, self._depth_ns, self._depth_rate = float("nan"), None, 0.0
        self.status = "locked"
        self._accept_position(frame.stamp_ns, pf)
        events.append(f"locked on the person {np.hypot(p[0], p[1]):.2f} m ahead")
        return self._status(box, None, p, pf, 1.0, events=events)

    def _not_in_front(self, pf: np.ndarray, pred: np.ndarray, base_pose: np.ndarray) -> bool:
        """A candidate clearly nearer the robot than where the target should be is what hid it (a passer-by
        between them, seed Table 4's occlusion switch), not the target: it gets no lenience for its position."""
        here = np.asarray(base_pose[:2], float)
        return float(np.hypot(*(pf - here))) >= float(np.hypot(*(pred - here))) - self.cfg.lock.in_front_margin

    def _search_radius(self, stamp_ns: int) -> float:
        """How far from the prediction a candidate counts as *where the target should be* (grows with time)."""
        lc = self.cfg.lock
        if self._last_ns is None:
            return 0.0
        dt = max((stamp_ns - self._last_ns) * 1e-9, 0.0)
        return min(lc.search_radius + lc.search_growth * dt, lc.search_max)

    def _gallery_mode(self) -> bool:
        return bool(self.cfg.reid.enabled and self.verifier is not None and getattr(self.verifier, "has_gallery", False)
                    and self.verifier.ready())

    def _reacquire(self, frame: RgbdFrame, base_pose: np.ndarray, events: list[str]) -> RgbdLockStatus:
        """Seed §2.3.2: "target matching continues until the correct following target is relocked"."""
        cands = self._candidates(frame, base_pose)
        pick = None
        blind = not self.cfg.reid.enabled
        if blind or self.verifier is None or not self.verifier.ready():
            pred = self.predicted(frame.stamp_ns)
            if pred is None and not blind:  # nothing to tell the target by (no appearance, no position): wait
                return self._status(None, None, None, None, 0.0, events=events)
            if not blind and self._last_ns is not None and \
                    (frame.stamp_ns - self._last_ns) * 1e-9 > self.cfg.lock.blind_relock_s:
                return self._status(None, None, None, None, 0.0, events=events)  # position says nothing any more
            if cands:  # the box nearest where the target should be, whoever it is
                key = (lambda c: float(np.hypot(*(c[2] - pred)))) if pred is not None else (lambda c: float(np.hypot(*c[1][:2])))
                box, p, pf = min(cands, key=key)
                if pred is None or key((box, p, pf)) <= self.cfg.lock.reacquire_radius:
                    pick = (box, p, pf)
            if pick is None:
                return self._status(None, None, None, None, 0.0, events=events)
        else:
            scored = []
            pred = self.predicted(frame.stamp_ns)
            radius = self._search_radius(frame.stamp_ns)
            for box, p, pf in cands:
                emb = self._embed_checked(frame, box)
                if emb is None:
                    continue
                # where the target should be, appearance may differ more (distance, pose, light): position is
                # strong evidence a few seconds after a loss (as the lidar lock's position_accept)
                near = pred is not None and float(np.hypot(*(pf - pred))) <= radius and \
                    self._not_in_front(pf, pred, base_pose)
                v = self.verifier.verify([emb], self.cfg.lock.near_factor if near else 1.0)
                if v.accepted:
                    scored.append((v.distance, box, p, pf))
            if not scored:
                self._streak = []
                return self._status(None, None, None, None, 0.0, events=events)
            _, box, p, pf = min(scored, key=lambda s: s[0])
            if self._streak and float(np.hypot(*(self._streak[-1][1] - pf))) > self.cfg.lock.jump_distance:
                self._streak = []
            self._streak.append((box, pf))
            if len(self._streak) < self.cfg.reid.samples:
                return self._status(None, None, None, None, 0.0, events=events)
            pick = (box, p, pf)
        box, p, pf = pick
        if not self._init_tracker(frame.rgb, box):
            self._streak = []
            return self._status(None, None, None, None, 0.0, events=events)
        self.status = "locked"
        self._streak = []
        self._last_depth, self._depth_ns, self._depth_rate = float("nan"), None, 0.0
        self._last, self._last_ns = None, None
        self._vel = np.zeros(2)  # the old target's velocity says nothing about the person found again
        self._accept_position(frame.stamp_ns, pf)
        if not self.cfg.reid.enabled:
            events.append("relocked on the nearest person (no re-identification)")
        elif self.verifier is None or not self.verifier.ready():
            events.append("relocked on the person where the target should be (no appearance model yet)")
        else:
            events.append("reappearance: re-identified and relocked")
        return self._status(box, None, p, pf, 1.0, "reappearance", events)
