"""Which box is the worker: the visual tracker's lock, its re-identification triggers and re-acquisition (seed 001 §2.2.3, §2.3.2).

Seed 001 tracks the worker with a single-object tracker (DiMP) and calls a person
re-identification network only at critical moments: "sudden changes in the
target's position between consecutive frames trigger the human re-identification
module" (§2.3.1), and so do the target's disappearance and reappearance (§2.2.3).
"If the mechanism is activated, the robot immediately pauses. Once the human
re-identification module completes the sampling and matching ... if the match is
successful, following resumes; if the match fails, the DIMP filter update is
suspended, and target matching continues until the correct following target is
relocked" (§2.3.2). :class:`RgbdLock` holds the same four statuses as the lidar
:class:`~pomona.follow.target.TargetLock`, so the supervisor is unchanged:

* ``none`` — nothing locked. :meth:`RgbdLock.start` locks on a given box (the
  seed annotates the first frame by hand; the lidar target projected into the
  image does the same); with ``acquire`` on, the nearest person the detector finds
  1–3 m ahead (seed 000's range) is locked — with a gallery and a named worker only
  one the gallery identifies as that worker;
* ``locked`` — the tracker's box is the target; its depth (elliptical mask, eqs.
  1–3) and the pinhole model give its position (base_link, then the fixed frame by
  odometry). A position ``jump_distance`` away from where the target's motion put
  it starts a verification (*sudden jump*); a tracker failure, a score below
  ``tracker.min_score`` or no valid depth for ``lost_after_s`` is a
  *disappearance*: the lock is ``lost``. More than ``refine.max_share`` of the mask
  nearer than the target's predicted depth is an *occlusion* (something passes in
  front): ``lost`` at once. Every ``learn_every``-th frame whose keypoint check passes
  is checked against the target's appearance and, if it still looks like it, teaches
  the verifier; ``drift_checks`` failures in a row (the tracker slid onto a crate at
  the target's depth) start a verification (*drift*);
* ``verifying`` — the robot pauses; ``reid.samples`` embeddings of the box (each
  passing the keypoint check, seed: "complete human keypoints (head and feet)")
  are put to the verifier: accepted → ``locked``, rejected → ``lost``. Nothing is
  learned meanwhile (seed: the template is not contaminated);
* ``lost`` — the robot stops; every frame the detector's person boxes that pass
  the keypoint check are embedded and the best match is verified (*reappearance*).
  ``reid.samples`` accepted frames in a row at one place re-initialise the tracker
  on that box → ``locked`` (:mod:`pomona.follow.rgbd.reacquire`). The lock never moves to another person silently: before
  the verifier has an appearance model (``ready()`` false) only the detector's box
  nearest where the target should be, within ``reacquire_radius``, is taken
  (position is then the only evidence, as on the lidar lock), and none when there is
  no position either.

:meth:`RgbdLock.start` (and acquisition) is a new target: what was known of an
earlier one, the verifier's online appearance model included, is forgotten. The
no-depth timeout ``lost_after_s`` runs from the last good position, or from the
first frame after :meth:`RgbdLock.start` when there has been none.
:meth:`RgbdLock.clock_reset` makes a locked target lost after a frame-clock jump.

With ``reid.enabled = false`` the lock is the tracker alone (seed Table 4's DiMP
row): no verification, and after a tracker failure the detector's box nearest the
target's predicted position is taken without asking who it is.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pomona.errors import InputError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.camera import CameraModel
from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.depth import DepthEstimate, target_depth, target_position
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.follow.rgbd.reacquire import Reacquire
from pomona.follow.rgbd.refine import occluded_share, refine_box
from pomona.follow.verify import Verifier
from pomona.geometry import se2_compose


@dataclass
class RgbdLockStatus:
    """What the lock says after a frame: status, the target box, its position (base_link and fixed frame)."""

    status: str  # none / locked / verifying / lost (the supervisor's Situation.lock)
    box: Box | None = None
    position: np.ndarray | None = None  # (3,) base_link, the box centre at the masked depth
    position_fixed: np.ndarray | None = None  # (2,) fixed (odom) frame
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))  # fixed frame, m/s
    depth: DepthEstimate | None = None
    score: float = 0.0
    trigger: str = ""
    events: list[str] = field(default_factory=list)


def _to_fixed(base_pose: np.ndarray, p_base: np.ndarray) -> np.ndarray:
    """A base_link point's (x, y) in the fixed frame of ``base_pose`` (x, y, yaw)."""
    return se2_compose(base_pose, np.array([p_base[0], p_base[1], 0.0]))[:2]


class RgbdLock(Reacquire):
    """Target box lock with re-identification (see the module docstring); one :meth:`update` per frame."""

    def __init__(self, camera: CameraModel, cfg: RgbdFollowConfig, tracker, verifier: Verifier | None,
                 embedder=None, keypoints=None, detector=None) -> None:
        self.camera = camera
        self.cfg = cfg
        self.tracker = tracker
        self.verifier = verifier
        self.embedder = embedder
        self.keypoints = keypoints
        self.detector = detector
        self.reset_all()

    # ---- state
    def reset_all(self) -> None:
        """Forget the target: back to ``none``."""
        self.status = "none"
        self._last: np.ndarray | None = None  # fixed-frame position of the last good observation
        self._last_ns: int | None = None
        self._vel = np.zeros(2)
        self._frames = 0
        self._samples: list[np.ndarray] = []
        self._verify_since: int | None = None
        self._streak: list[tuple[Box, np.ndarray]] = []
        self._pending_box: Box | None = None
        self._started_ns: int | None = None  # first frame after start(): the no-depth timeout runs from here
        self._last_depth, self._depth_ns, self._depth_rate = float("nan"), None, 0.0
        self._init_error = ""
        self._drift = 0  # appearance checks failed in a row while locked
        self._detected: tuple | None = None  # (frame stamp, the detector's boxes of that frame)

    def _forget_appearance(self) -> None:
        """A new target: the verifier's online model starts afresh (a gallery is kept; as the lidar lock)."""
        reset = getattr(self.verifier, "reset", None)
        if reset is not None:
            reset()

    def _init_tracker(self, rgb: np.ndarray, box: Box) -> bool:
        """Start the tracker on ``box``; False (and the tracker reset) when it refuses the box (too small, at the
        edge: OpenCV's trackers assert on such ROIs) — the caller treats that as no candidate."""
        try:
            self.tracker.init(rgb, box)
        except Exception as exc:  # cv2.error or InputError from the wrapper: never a crash mid-run
            self.tracker.reset()
            self._init_error = f"{type(exc).__name__}: {exc}"
            return False
        return True

    def _check_frame(self, frame: RgbdFrame) -> None:
        if frame.shape != (self.camera.height, self.camera.width):
            raise InputError(f"frame {frame.shape[1]}×{frame.shape[0]} does not match the "
                             f"{self.camera.width}×{self.camera.height} camera model")

    def start(self, frame: RgbdFrame, box: Box) -> None:
        """Lock on ``box`` in ``frame`` (seed 001: the first frame is annotated by hand); a new target.

        Everything known about an earlier target (position, velocity, reference depth, the verifier's online
        appearance model) is forgotten. InputError when the box lies outside the image.
        """
        self._check_frame(frame)
        clipped = box.clip(frame.shape[1], frame.shape[0])
        if clipped is None:
            raise InputError(f"the start box {box} lies outside the {frame.shape[1]}×{frame.shape[0]} image")
        self.tracker.init(frame.rgb, clipped)
        self.reset_all()
        self._forget_appearance()
        self.status = "locked"
        self._pending_box = clipped

    def clock_reset(self, stamp_ns: int) -> list[str]:
        """The frame clock jumped: a locked target becomes lost, to be found again (as the lidar lock's
        ``tracker_reset``); its appearance model and last position are kept, its velocity and timing are not."""
        self._vel = np.zeros(2)
        if self._last is not None:
            self._last_ns = int(stamp_ns)
        if self.status in ("locked", "verifying"):
            self.status = "lost"
            self._samples, self._streak, self._verify_since, self._pending_box = [], [], None, None
            self.tracker.reset()
            return ["target lost (frame clock jump)"]
        return []

    def predicted(self, stamp_ns: int) -> np.ndarray | None:
        """Where the target should be now (fixed frame): the last position moved by its velocity (≤ 1 s)."""
        if self._last is None or self._last_ns is None:
            return None
        dt = min(max((stamp_ns - self._last_ns) * 1e-9, 0.0), 1.0)
        return self._last + self._vel * dt

    # ---- per frame
    def update(self, frame: RgbdFrame, base_pose: np.ndarray) -> RgbdLockStatus:
        """Advance the lock by one frame; ``base_pose`` is base_link's (x, y, yaw) in the fixed frame."""
        events: list[str] = []
        self._check_frame(frame)
        pose = np.asarray(base_pose, float).reshape(-1)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            raise InputError(f"base_pose must be a finite (x, y, yaw), not {np.asarray(base_pose).tolist()}")
        base_pose = pose
        self._frames += 1
        if self.status == "none":
            return self._acquire(frame, base_pose, events)
        if self.status == "lost":
            return self._reacquire(frame, base_pose, events)
        return self._track(frame, base_pose, events)

    def _observe(self, frame: RgbdFrame, box: Box, base_pose: np.ndarray, expected: float | None = None):
        """Depth and position of ``box``: ``(estimate, p_base or None, p_fixed or None)``; ``expected``: the
        target's recent depth, which gates the mask's pixels (:func:`~pomona.follow.rgbd.depth.target_depth`)."""
        # the gate is the occlusion margin: an occluder's nearer pixels never pull the median (they raise the
        # occlusion share instead), nor does the background seen between the legs
        est = target_depth(frame.depth, box, self.cfg.depth, expected, gate=self.cfg.refine.occlusion_margin + 0.05)
        if not est.ok:
            return est, None, None
        p = target_position(self.camera, box, est)
        return est, p, _to_fixed(base_pose, p)

    def _accept_position(self, stamp_ns: int, p_fixed: np.ndarray) -> None:
        """A trusted observation: update the position and the (smoothed) velocity."""
        if self._last is not None and self._last_ns is not None:
            dt = (stamp_ns - self._last_ns) * 1e-9
            if dt > 1e-3:
                a = min(dt / max(self.cfg.lock.velocity_smoothing_s, 1e-3), 1.0)
                self._vel = (1 - a) * self._vel + a * (p_fixed - self._last) / dt
        self._last, self._last_ns = p_fixed.copy(), stamp_ns

    def _status(self, box, est, p, pf, score, trigger="", events=None) -> RgbdLockStatus:
        return RgbdLockStatus(self.status, box, p, pf, self._vel.copy(), est, float(score), trigger, events or [])

    def _track(self, frame: RgbdFrame, base_pose: np.ndarray, events: list[str]) -> RgbdLockStatus:
        lc = self.cfg.lock
        if self._pending_box is not None:  # the first frame after start(): the box given is the observation
            box, score, self._pending_box = self._pending_box, 1.0, None
            self._started_ns = frame.stamp_ns
        else:
            res = self.tracker.update(frame.rgb)
            box, score = res.box, res.score
        stamp = frame.stamp_ns
        if box is None or score < self.cfg.tracker.min_score:
            why = "the tracker lost the target" if box is None else f"tracker score {score:.2f} < {self.cfg.tracker.min_score:g}"
            return self._lose(frame, events, f"disappearance: {why}", score)
        expected = self.expected_depth(frame.stamp_ns)
        est, p, pf = self._observe(frame, box, base_pose, expected)
        if pf is None:
            since = self._last_ns if self._last_ns is not None else self._started_ns
            if since is not None and (stamp - since) * 1e-9 > lc.lost_after_s:
                return self._lose(frame, events, f"disappearance: no valid depth for the target ({est.reason})", score)
            return self._status(box, est, None, None, score, events=events)
        if self.status == "verifying":
            return self._verify(frame, box, est, p, pf, score, events)
        pred = self.predicted(stamp)
        jump = float(np.hypot(*(pf - pred))) if pred is not None else 0.0
        hidden = occluded_share(frame.depth, box, expected, self.cfg.refine, self.cfg.depth)
        if self.cfg.reid.enabled and hidden > self.cfg.refine.max_share:
            # something passes in front: the box's depth and appearance are about to be the occluder's, so the
            # target counts as gone (the robot stops) until the detector and ReID find it again
            return self._lose(frame, events, f"occlusion: {hidden:.0%} of the target's mask is nearer than the target",
                              score, "occlusion")
        if self.cfg.reid.enabled and jump > lc.jump_distance:
            self.status, self._samples, self._verify_since = "verifying", [], stamp
            events.append(f"sudden jump: the target moved {jump:.2f} m from where it was going; re-identifying")
            return self._verify(frame, box, est, p, pf, score, events, trigger="jump")
        box = self._refine(frame, box, est)
        self._update_depth(est.depth, stamp)
        self._accept_position(stamp, pf)
        if self.cfg.reid.enabled and self.verifier is not None and self._frames % lc.learn_every == 0:
            emb = self._embed_checked(frame, box)
            if emb is not None and self.verifier.ready():
                # the box must still look like the target before it teaches the model (seed §2.2.3: no template
                # contamination): a tracker that slid onto a crate or a passer-by without a jump shows here
                if not self._still_the_target(emb):
                    self._drift += 1
                    if self._drift >= lc.drift_checks:
                        self._drift = 0
                        self.status, self._samples, self._verify_since = "verifying", [], stamp
                        events.append(f"drift: the tracked box no longer looks like the target ({lc.drift_checks} "
                                      "checks in a row); re-identifying")
                        return self._status(box, est, p, pf, score, "drift", events)
                    emb = None
                else:
                    self._drift = 0
            if emb is not None:
                self.verifier.learn(emb)
        return self._status(box, est, p, pf, score, events=events)

    def _update_depth(self, z: float, stamp_ns: int) -> None:
        """Keep the target's last masked depth and its rate of change (smoothed over ``depth_smoothing_s``)."""
        if np.isfinite(self._last_depth) and self._depth_ns is not None:
            dt = (stamp_ns - self._depth_ns) * 1e-9
            if dt > 1e-3:
                a = min(dt / self.cfg.refine.depth_smoothing_s, 1.0)
                self._depth_rate = (1 - a) * self._depth_rate + a * (z - self._last_depth) / dt
        else:
            self._depth_rate = 0.0
        self._last_depth, self._depth_ns = float(z), stamp_ns

    def expected_depth(self, stamp_ns: int) -> float:
        """The target's depth predicted for ``stamp_ns`` (NaN: none yet): the last one moved on by its rate, so a
        worker the robot closes in on is not taken for an occluder (at most 0.5 s ahead)."""
        if not np.isfinite(self._last_depth) or self._depth_ns is None:
            return float("nan")
        dt = min(max((stamp_ns - self._depth_ns) * 1e-9, 0.0), 0.5)
        return self._last_depth + self._depth_rate * dt

    def _refine(self, frame: RgbdFrame, box: Box, est: DepthEstimate) -> Box:
        """The box fitted to the person's depth silhouette; the tracker restarts on it when they differ."""
        rc = self.cfg.refine
        if not rc.enabled:
            return box
        fit = refine_box(frame.depth, box, est.depth, self.camera, rc, self.cfg.depth)
        if fit is None:
            return box
        if fit.iou(box) < rc.reinit_iou:  # KCF and MOSSE keep the first box's size: give them the body's
            if not self._init_tracker(frame.rgb, fit):
                self._init_tracker(frame.rgb, box)  # keep tracking the tracker's own box
                return box
        return fit

    def _still_the_target(self, emb: np.ndarray) -> bool:
        """The drift check: does the tracked box still look like what was being tracked? Against the embeddings
        learned while following (cosine ≥ 1 − near_factor × (1 − min_similarity)); a gallery's views are taken at
        2.5 m, full body, and a worker 1.6 m in front of the camera (head or feet cut) does not match them as well,
        so in gallery mode the recent views decide (the gallery decides at the re-identification triggers)."""
        lc = self.cfg.lock
        if getattr(self.verifier, "has_gallery", False):
            learned = np.asarray(self.verifier.learned, float)
            if learned.size == 0:
                return True
            limit = 1.0 - lc.near_factor * (1.0 - self.cfg.reid.min_similarity)
            return float(np.max(learned @ np.asarray(emb, float))) >= limit
        return self.verifier.verify([emb], lc.near_factor).accepted

    def _embed_checked(self, frame: RgbdFrame, box: Box) -> np.ndarray | None:
        """The box's embedding when the keypoint check passes (seed: head and feet visible), else None."""
        if self.embedder is None:
            return None
        if self.keypoints is not None and not self.keypoints.check(frame.rgb, frame.depth, box).ok:
            return None
        return self.embedder.embed(frame.rgb, frame.depth, box)

    def _verify(self, frame, box, est, p, pf, score, events, trigger="") -> RgbdLockStatus:
        """Collect ``reid.samples`` embeddings of the tracked box, then accept (locked) or reject (lost)."""
        if self.verifier is None or not self.verifier.ready():
            # nothing to compare with: conservative (seed §3.2.2 prefers a correct loss to a wrong track)
            return self._lose(frame, events, "no appearance model to re-identify with yet", score, trigger)
        emb = self._embed_checked(frame, box)
        if emb is not None:
            self._samples.append(emb)
        if len(self._samples) >= self.cfg.reid.samples:
            verdict = self.verifier.verify(self._samples)
            self._samples = []
            if verdict.accepted:
                self.status = "locked"
                self._last, self._last_ns = None, None
                self._last_depth, self._depth_ns, self._depth_rate = float("nan"), None, 0.0
                self._update_depth(est.depth, frame.stamp_ns)
                self._accept_position(frame.stamp_ns, pf)
                events.append(f"re-identified: it is the target (distance {verdict.distance:.3f})")
                return self._status(box, est, p, pf, score, trigger, events)
            return self._lose(frame, events, f"re-identification rejected the box (distance {verdict.distance:.3f})",
                              score, trigger)
        if self._verify_since is not None and (frame.stamp_ns - self._verify_since) * 1e-9 > self.cfg.lock.max_verify_s:
            return self._lose(frame, events, "re-identification found no view with head and feet in time", score, trigger)
        return self._status(box, est, p, pf, score, trigger, events)

    def _lose(self, frame, events, why: str, score: float, trigger: str = "") -> RgbdLockStatus:
        self.status = "lost"
        self._samples, self._streak, self._verify_since = [], [], None
        self.tracker.reset()
        events.append(f"target lost ({why})")
        return self._status(None, None, None, None, score, trigger or "disappearance", events)
