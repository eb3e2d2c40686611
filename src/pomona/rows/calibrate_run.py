"""Calibrating a recording: one servo revolution's beams → :func:`pomona.rows.calibrate.calibrate` (seed 004 §3.1.1).

Reads ``/scan`` and ``/servo`` of a recording of the servo turning a full revolution
in a structured scene (the simulator's ``rows-room``: 27.5°/s, as the seed's indoor
run), gives every valid beam its servo angle by eq. 14 (:mod:`.timesync`) and
calibrates. With the simulator's ``/truth/extrinsics`` present the error of the
estimate against the truth is reported too. The result is written as a YAML
fragment of :class:`~pomona.rows.config.RowsConfig` (``assembly.extrinsic_*``), ready
for ``pomona rows navline --config``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.rows.assemble import Extrinsics
from pomona.rows.calibrate import CalibrationResult, calibrate
from pomona.rows.config import RowsConfig
from pomona.rows.recording import _joint_series
from pomona.rows.timesync import servo_angle_at

TRUTH_TOPIC = "/truth/extrinsics"


def revolution_beams(rec, cfg: RowsConfig, *, max_turns: float = 1.05) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ranges, beam angles and servo angles (flat, per valid beam) from the start of the encoder stream.

    Scans are read until the servo has turned ``max_turns`` revolutions (a little over
    one, so :func:`~pomona.rows.calibrate.split_revolution` has a whole turn).
    """
    enc_t, enc = _joint_series(rec, cfg.servo_topic, (cfg.servo_joint,), "position")
    theta = np.unwrap(enc[:, 0])
    a = cfg.assembly
    offset = int(round(a.encoder_offset_s * 1e9))
    turned = np.abs(theta - theta[0])
    stop_t = enc_t[np.searchsorted(turned, max_turns * 2 * np.pi)] if turned[-1] >= max_turns * 2 * np.pi else enc_t[-1]
    rs, angs, ths = [], [], []
    for scan in rec.scans(rec.resolve_topic(cfg.scan_topic)):
        if scan.stamp_ns > stop_t - offset:
            break
        t = scan.beam_stamps_ns()
        r = scan.ranges.astype(np.float64)
        ok = np.isfinite(r) & (r > max(scan.range_min, a.min_range)) & (r < min(scan.range_max, a.max_range))
        if not ok.any():
            continue
        sync = servo_angle_at(t[ok], enc_t, theta, max_gap_ns=int(a.max_encoder_gap_s * 1e9), offset_ns=offset)
        rs.append(r[ok][sync.valid])
        angs.append(scan.angles()[ok][sync.valid])
        ths.append(sync.theta[sync.valid])
    if not rs:
        raise InputError("no scan beam falls within the encoder stream", path=rec.path)
    return np.concatenate(rs), np.concatenate(angs), np.concatenate(ths)


@dataclass(frozen=True)
class RecordingCalibration:
    """A calibration of a recording, and its error against the simulator's truth when there is one."""

    result: CalibrationResult
    beams: int
    truth: Extrinsics | None

    def errors(self) -> dict | None:
        """Estimate − truth of the estimated parameters (deg, mm), or None without truth."""
        if self.truth is None:
            return None
        e, t = self.result.extrinsics, self.truth
        names = ("roll", "pitch", "yaw")
        out = {f"{n}_deg": float(np.degrees(e.rpy[i] - t.rpy[i])) for i, n in enumerate(names)}
        out.update({f"{n}_mm": 1000.0 * float(e.xyz[i] - t.xyz[i]) for i, n in enumerate("xyz")})
        return out

    def yaml_text(self) -> str:
        """The RowsConfig fragment with the calibrated extrinsics."""
        e = self.result.extrinsics
        rpy = ", ".join(f"{v:.6f}" for v in np.degrees(e.rpy))
        xyz = ", ".join(f"{v:.7f}" for v in e.xyz)
        return ("# pomona rows calibrate: lidar-to-servo extrinsics (seed 004 §3.1.1); use with --config\n"
                f"assembly:\n  extrinsic_rpy_deg: [{rpy}]\n  extrinsic_xyz: [{xyz}]\n")


def _truth(rec) -> Extrinsics | None:
    if TRUTH_TOPIC not in rec.topic_names:
        return None
    msg = next((m.msg for m in rec.messages([TRUTH_TOPIC])), None)
    if msg is None:
        return None
    from scipy.spatial.transform import Rotation

    q = msg.transform.rotation
    ypr = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_euler("ZYX")
    tr = msg.transform.translation
    return Extrinsics((float(ypr[2]), float(ypr[1]), float(ypr[0])), (tr.x, tr.y, tr.z))


def calibrate_recording(path: str | Path, cfg: RowsConfig | None = None, **kwargs) -> RecordingCalibration:
    """Calibrate from the first revolution in the recording at ``path`` (``kwargs`` go to ``calibrate``).

    The prior (and the unobservable roll and t_x) come from ``cfg.assembly``.
    """
    from pomona.io.reader import open_recording

    cfg = cfg or RowsConfig()
    prior = Extrinsics.from_degrees(cfg.assembly.extrinsic_rpy_deg, cfg.assembly.extrinsic_xyz)
    with open_recording(path) as rec:
        r, a, th = revolution_beams(rec, cfg)
        truth = _truth(rec)
    res = calibrate(r, a, th, initial=prior, **kwargs)
    return RecordingCalibration(res, int(r.size), truth)
