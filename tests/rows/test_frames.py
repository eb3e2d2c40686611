"""The streaming FrameAssembler on synthetic streams: masking, lagging and missing streams, empty sweeps, the buffer cap."""

from __future__ import annotations

import numpy as np
import pytest

from pomona.config import load_config
from pomona.rows.config import RowsConfig
from pomona.rows.frames import FrameAssembler
from pomona.rows.navline import NavLineEstimator
from pomona.types import LaserScan

S = 1_000_000_000
N_BEAMS, INC, DT = 1081, np.radians(0.25), 1 / 30 / 1440


def encoder(seconds: float, stalled: bool = False):
    t = np.arange(int(seconds * 180) + 1) * (S // 180)
    phase = (t / S * 7.5) % 120.0
    deg = np.zeros(t.size) if stalled else np.where(phase < 60, -30 + phase, 90 - phase)
    return t.astype(np.int64), np.radians(np.round(deg / 0.08) * 0.08)


def wheels(seconds: float, v: float = 0.5):
    t = (np.arange(int(seconds * 50) + 1) * (S // 50)).astype(np.int64)
    return t, np.full((t.size, 4), v / 0.1)


def imu(seconds: float):
    t = (np.arange(int(seconds * 200) + 1) * (S // 200)).astype(np.int64)
    return t, np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))


def scans(seconds: float, ranges=None):
    """30 Hz scans; ``ranges(k)`` gives scan k's ranges (default: 5 m everywhere)."""
    out = []
    for k in range(int(seconds * 30)):
        r = np.full(N_BEAMS, 5.0, np.float32) if ranges is None else ranges(k)
        out.append(LaserScan(r, -np.radians(135), INC, 0.05, 25.0, stamp_ns=k * (S // 30), time_increment=DT))
    return out


def cfg(*overrides):
    return load_config(RowsConfig, None, list(overrides))


def feed(asm, enc, wh, im, sc):
    if wh is not None:
        asm.add_wheels(*wh)
    if im is not None:
        asm.add_imu(*im)
    asm.add_encoder(*enc)
    return [f for s in sc for f in asm.add_scan(s)] + asm.finish()


def test_nan_inf_zero_and_out_of_range_beams_never_become_points():
    bad = {0: np.nan, 1: np.inf, 2: 0.0, 3: 30.0, 4: 25.0, 5: 0.01, 6: -1.0}

    def ranges(k):
        r = np.full(N_BEAMS, 5.0, np.float32)
        for i, v in bad.items():
            r[i::50] = v
        return r

    asm = FrameAssembler(cfg("motion.enabled=false"))  # points stay where the beams put them
    frames = feed(asm, encoder(17), wheels(17), imu(17), scans(16.5, ranges))
    assert len(frames) == 2
    assert np.allclose(np.linalg.norm(frames[0].points, axis=1), 5.0, atol=1e-4)  # only the 5 m beams survive
    n_bad = sum(len(range(i, N_BEAMS, 50)) for i in bad)
    assert asm.stats["invalid_range"] > 0 and asm.stats["invalid_range"] % n_bad == 0


def test_lagging_wheels_are_waited_for_and_give_the_same_frames():
    enc, wh, im, sc = encoder(17), wheels(17), imu(17), scans(16.5)
    ref = feed(FrameAssembler(cfg()), enc, wh, im, sc)
    asm = FrameAssembler(cfg())
    asm.add_imu(*im)
    asm.add_encoder(*enc)
    early = wh[0] < 5 * S
    asm.add_wheels(wh[0][early], wh[1][early])  # the wheel stream is behind the scans by seconds
    out = [f for s in sc for f in asm.add_scan(s)]
    assert out == []  # nothing emitted while the motion over the sweep is unknown
    asm.add_wheels(wh[0][~early], wh[1][~early])
    out += asm.add_scan(scans(16.6)[-1]) + asm.finish()
    assert [f.stamp_ns for f in out] == [f.stamp_ns for f in ref]
    np.testing.assert_allclose(out[0].points, ref[0].points, atol=1e-5)


def test_an_empty_sweep_keeps_the_motion_for_the_next_prediction():
    def ranges(k):  # the second sweep (8–16 s) sees nothing
        return np.full(N_BEAMS, np.nan if 8 * 30 <= k < 16 * 30 else 5.0, np.float32)

    frames = feed(FrameAssembler(cfg()), encoder(25), wheels(25), imu(25), scans(24.5, ranges))
    assert [round(f.stamp_ns / S) for f in frames] == [8, 24]
    lo, hi = frames[1].track.span_ns
    assert lo <= frames[0].stamp_ns and hi >= frames[1].stamp_ns  # the track spans the gap: eq. 23 has the motion
    rot, trans = frames[1].track.relative(frames[0].stamp_ns, frames[1].stamp_ns)
    assert trans[0] == pytest.approx(-8.0, abs=0.05)  # 16 s at 0.5 m/s: the old O3d is 8 m behind


def test_no_wheels_without_motion_compensation_still_assembles():
    frames = feed(FrameAssembler(cfg("motion.enabled=false")), encoder(17), None, imu(17), scans(16.5))
    assert len(frames) == 2 and not any(f.deskewed for f in frames) and all(f.track is None for f in frames)
    with pytest.raises(Exception, match="wheel"):
        feed(FrameAssembler(cfg()), encoder(17), None, imu(17), scans(16.5))


def test_the_stretch_after_the_last_turn_is_a_frame_when_it_spans_a_sweep():
    # the encoder runs a little past the last scan, as in the simulator: the tail sweep is still emitted
    frames = feed(FrameAssembler(cfg()), encoder(16.05), wheels(17), imu(17), scans(16.0))
    assert [round(f.stamp_ns / S) for f in frames] == [8, 16]


def test_a_stalled_servo_does_not_grow_the_buffer_without_bound():
    asm = FrameAssembler(cfg("assembly.max_buffer_s=5"))
    feed_enc, feed_wh, feed_im = encoder(40, stalled=True), wheels(40), imu(40)
    asm.add_wheels(*feed_wh)
    asm.add_imu(*feed_im)
    asm.add_encoder(*feed_enc)
    for s in scans(40):
        assert asm.add_scan(s) == []
    span = (asm._parts[-1][1] - asm._parts[0][0]) / S
    assert span <= 5.1 and any("dropped" in n for n in asm.notes)


def test_bad_config_ranges_are_refused():
    from pomona.errors import ConfigError

    with pytest.raises(ConfigError, match="min_range"):
        cfg("assembly.min_range=30")
    with pytest.raises(ConfigError, match="x_min"):
        cfg("split.x_min=20")


def test_reanchoring_moves_the_old_alley_line_to_the_robots_alley():
    """After a U-turn into the next alley eq. 23 carries the old centre line along; it is moved by whole spacings."""
    from pomona.geometry import quat_from_euler
    from pomona.rows.lines import Line
    from pomona.rows.odometry import MotionTrack

    t = np.array([0, 20 * S], np.int64)
    track = MotionTrack(t, np.array([[0, 0, 0, 1.0], quat_from_euler(0, 0, np.pi)]), np.array([[0, 0, 0], [0, 4.0, 0]]))
    for reanchor, expect in ((True, 0.0), (False, 4.0)):
        est = NavLineEstimator(cfg(f"split.reanchor={str(reanchor).lower()}"))
        est.last, est.last_ns, est._moved_ns = Line(0.0, 0.0), 0, 0
        assert est.predict(20 * S, track).b == pytest.approx(expect, abs=1e-9)
