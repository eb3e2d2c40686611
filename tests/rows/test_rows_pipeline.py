"""The navigation-line pipeline end to end on a simulated rolling-lidar recording, and its bad-input paths."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pomona.errors import InputError
from pomona.io.reader import open_recording
from dataclasses import replace

from pomona.rows.frames import FrameAssembler
from pomona.rows.navline import NavLineEstimator
from pomona.rows.pipeline import read_navlines, run_recording
from pomona.rows.recording import read_streams
from pomona.rows.report import evaluate_lines

pytestmark = pytest.mark.slow


def assemble(rec, cfg, *, encoder=None):
    """All frames of an open recording through a fresh FrameAssembler (``encoder``: replace the encoder stream)."""
    s = read_streams(rec, cfg)
    asm = FrameAssembler(cfg, lever_arm=s.lever_arm)
    asm.add_wheels(s.wheel_t, s.wheel_speed)
    if s.imu_t is not None:
        asm.add_imu(s.imu_t, s.imu_q)
    asm.add_encoder(*(encoder if encoder is not None else (s.enc_t, s.enc_theta)))
    return [f for scan in rec.scans("/scan") for f in asm.add_scan(scan)] + asm.finish(), s


@pytest.fixture(scope="module")
def frames(rows_bag, rows_cfg):
    """The assembled frames of the shared recording."""
    with open_recording(rows_bag) as rec:
        out, _ = assemble(rec, rows_cfg)
    return out, None


def test_two_sweeps_two_lines_close_to_the_truth(rows_bag, rows_cfg):
    run = run_recording(rows_bag, rows_cfg)
    assert [r.status for r in run.results] == ["both", "both"]
    ev = evaluate_lines([r.stamp_ns for r in run.results], [r.line.k for r in run.results],
                        [r.line.b for r in run.results], rows_bag)
    # floors well inside the seed's 0.016–0.023 m and 0.146–0.272° (BENCHMARKS.md has the measured figures)
    assert np.all(ev.distance_m < 0.03), ev.distance_m
    assert np.all(ev.angle_deg < 0.4), ev.angle_deg
    # frames are published at the ends of the sweeps: 8 s and 16 s after the start (± one encoder step and offset)
    t0 = 1_700_000_000 * 10**9
    np.testing.assert_allclose([(r.stamp_ns - t0) * 1e-9 for r in run.results], [8.0, 16.0], atol=0.05)


def test_motion_compensation_matters(rows_bag, rows_cfg, frames):
    """A frame's trunk points scatter more without deskew: the row lines' inliers are fewer."""
    fr, _ = frames
    full = NavLineEstimator(rows_cfg).update(fr[1])
    cfg_raw = rows_cfg.model_copy(update={"motion": rows_cfg.motion.model_copy(update={"enabled": False})})
    with open_recording(rows_bag) as rec:
        raw, _ = assemble(rec, cfg_raw)
    assert not raw[1].deskewed and fr[1].deskewed
    assert raw[1].track is not None  # the wheels still move the predicted centre line (eq. 23)
    # without deskew the 4 m driven in the sweep smears each trunk along x: fewer points are vertical trunks
    no = NavLineEstimator(cfg_raw).update(raw[1])
    assert full.counts["left_inliers"] + full.counts["right_inliers"] > no.counts["left_inliers"] + no.counts["right_inliers"]


def test_calibration_matters(rows_bag, rows_cfg):
    """Zero extrinsics instead of the assembly error's: the lines are worse (BENCHMARKS: 46 vs 8 mm)."""
    def mean_error(cfg):
        run = run_recording(rows_bag, cfg)
        ev = evaluate_lines([r.stamp_ns for r in run.results], [r.line.k for r in run.results],
                            [r.line.b for r in run.results], rows_bag)
        return float(ev.distance_m.mean())

    zero = rows_cfg.model_copy(update={"assembly": rows_cfg.assembly.model_copy(
        update={"extrinsic_rpy_deg": (0.0, 0.0, 0.0), "extrinsic_xyz": (0.0, 0.0, 0.0)})})
    assert mean_error(zero) > mean_error(rows_cfg) + 0.01


def test_one_row_hidden_falls_back_to_the_other_row(frames, rows_cfg):
    fr, _ = frames
    f = fr[0]
    keep = f.points[:, 1] > -0.5  # the right row is gone (occluded, missing)
    hidden = replace(f, points=f.points[keep], beam_ns=f.beam_ns[keep], intensity=f.intensity[keep])
    res = NavLineEstimator(rows_cfg).update(hidden)
    assert res.status == "left-only" and res.right is None
    assert res.line.b == pytest.approx(res.left.b - 2.0 * np.hypot(1.0, res.left.k), abs=1e-9)  # half the 4 m spacing
    assert abs(res.line.b) < 0.1


def test_all_ground_frame_gives_no_line_and_keeps_the_prediction(frames, rows_cfg):
    fr, _ = frames
    est = NavLineEstimator(rows_cfg)
    first = est.update(fr[0])
    f = fr[1]
    low = f.points[:, 2] < -0.42  # only the ground
    ground = replace(f, points=f.points[low], beam_ns=f.beam_ns[low], intensity=f.intensity[low])
    res = est.update(ground)
    assert res.status == "predicted" and res.line is None
    assert est.last is first.line  # the next frame is still predicted from the last line found
    again = est.predict(f.stamp_ns, f.track)  # eq. 23 from the last line found, moved by the 4 m driven since
    assert (res.predicted.k, res.predicted.b) == pytest.approx((again.k, again.b), abs=1e-12)
    assert abs(res.predicted.b - first.line.b) < 0.1 and (res.predicted.k, res.predicted.b) != (first.line.k, first.line.b)


def test_encoder_gap_drops_beams_and_is_counted(rows_bag, rows_cfg):
    with open_recording(rows_bag) as rec:
        s = read_streams(rec, rows_cfg)
        t = (s.enc_t - s.enc_t[0]) * 1e-9
        gap = (t > 3.0) & (t < 3.5)  # half a second without encoder samples
        out, _ = assemble(rec, rows_cfg, encoder=(s.enc_t[~gap], s.enc_theta[~gap]))
    assert len(out) == 2 and out[0].dropped_beams > 10 * 1081 and out[1].dropped_beams == 0
    lost = (out[0].beam_ns - s.enc_t[0]) * 1e-9
    assert not np.any((lost > 3.06) & (lost < 3.44))  # no beam was guessed inside the gap


def test_encoder_starting_late_leaves_early_beams_out(rows_bag, rows_cfg):
    with open_recording(rows_bag) as rec:
        s = read_streams(rec, rows_cfg)
        late = s.enc_t >= s.enc_t[0] + 2_000_000_000
        out, _ = assemble(rec, rows_cfg, encoder=(s.enc_t[late], s.enc_theta[late]))
    # the first stretch (2–8 s, 45°) is less than a sweep: dropped; the next one is whole
    assert len(out) == 1 and out[0].beam_ns.min() >= s.enc_t[0] + 7_900_000_000


def test_streams_in_any_interleaving_give_the_same_frames(rows_bag, rows_cfg, frames):
    """Live order — encoder, wheels, IMU and scans interleaved by time — equals the offline order."""
    with open_recording(rows_bag) as rec:
        s = read_streams(rec, rows_cfg)
        scans = list(rec.scans("/scan"))
    asm = FrameAssembler(rows_cfg, lever_arm=s.lever_arm)
    live = []
    for scan in scans:
        end = scan.stamp_ns + 30_000_000
        for series, add, vals in ((s.enc_t, asm.add_encoder, s.enc_theta), (s.wheel_t, asm.add_wheels, s.wheel_speed),
                                  (s.imu_t, asm.add_imu, s.imu_q)):
            m = (series > end - 33_333_334) & (series <= end)
            if m.any():
                add(series[m], vals[m])
        live += asm.add_scan(scan)
    live += asm.finish()
    offline = frames[0]
    assert len(live) == len(offline) == 2
    for a, b in zip(live, offline):
        assert a.stamp_ns == b.stamp_ns and a.points.shape == b.points.shape
        np.testing.assert_allclose(a.points, b.points, atol=1e-6)


def test_no_imu_is_a_documented_planar_fallback(rows_bag, rows_cfg):
    cfg = rows_cfg.model_copy(update={"imu_topic": "/no_such_imu"})
    run = run_recording(rows_bag, cfg)
    assert any("planar" in n for n in run.notes)
    ev = evaluate_lines([r.stamp_ns for r in run.results], [r.line.k for r in run.results],
                        [r.line.b for r in run.results], rows_bag)
    assert np.all(ev.distance_m < 0.05)


def test_missing_servo_topic_names_it(rows_bag, rows_cfg):
    cfg = rows_cfg.model_copy(update={"servo_topic": "/encoder"})
    with pytest.raises(InputError, match="/encoder"):
        run_recording(rows_bag, cfg)


def test_a_servo_that_never_sweeps_is_an_error(tmp_path, rows_cfg):
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    bag = tmp_path / "stuck.mcap"
    simulate(load_scenario("rows-centre", ["rolling.omega_deg_s=0.5"]), 1, bag, duration=2.0, threads=1)  # 1° in 2 s
    with pytest.raises(InputError, match="never swept"):
        run_recording(bag, rows_cfg)


def test_cli_navline_evaluate_mcap_json(rows_bag, tmp_path):
    from typer.testing import CliRunner

    from pomona.cli.main import app
    from tests.rows.conftest import true_extrinsics_overrides

    sets = [a for o in true_extrinsics_overrides() for a in ("--set", o)]
    out, mc, js, png = tmp_path / "nl.csv", tmp_path / "scene.mcap", tmp_path / "run.json", tmp_path / "f.png"
    r = CliRunner().invoke(app, ["rows", "navline", str(rows_bag), "--out", str(out), "--mcap", str(mc), "--json",
                                 str(js), "--figure", str(png), "-q", *sets])
    assert r.exit_code == 0, r.output
    assert "INITIALIZATION" not in r.output
    assert out.read_text().splitlines()[0] == "stamp_ns,k,b"
    st, k, b = read_navlines(out)
    assert st.size == 2 and np.all(np.abs(b) < 0.05)
    summary = json.loads(js.read_text())
    assert summary["frames"] == 2 and summary["errors"]["frames"] == 2
    assert summary["errors"]["mean_distance_error_m"] < 0.03
    assert png.stat().st_size > 10_000
    with open_recording(mc) as rec:
        assert {"/rows/cloud", "/rows/trunks", "/rows/lines", "/rows/navline", "/rows/ground"} <= set(rec.topic_names)
        clouds = list(rec.clouds("/rows/trunks"))
        assert len(clouds) == 2 and all(c.xyz.shape[0] > 100 for c in clouds)
    r2 = CliRunner().invoke(app, ["rows", "evaluate", str(out), "--truth", str(rows_bag), "--json"])
    assert r2.exit_code == 0, r2.output
    assert json.loads(r2.output)["frames"] == 2
    # an existing output is refused, not overwritten
    r3 = CliRunner().invoke(app, ["rows", "navline", str(rows_bag), "--out", str(out), "-q"])
    assert r3.exit_code == 2 and "exists" in r3.output


def test_navline_csv_with_a_bad_header_is_refused(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("t,k,b\n1,0,0\n")
    with pytest.raises(InputError, match="stamp_ns,k,b"):
        read_navlines(p)


def test_a_row_line_across_the_prediction_is_not_kept(frames, rows_cfg):
    """A line far from the predicted rows' direction is dropped, so it cannot poison the next prediction."""
    fr, _ = frames
    f = fr[0]
    c, s = np.cos(np.radians(60)), np.sin(np.radians(60))
    turned = replace(f, points=f.points @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], np.float32).T)
    cfg = rows_cfg.model_copy(update={"ransac": rows_cfg.ransac.model_copy(update={"max_slope_deg": 89.0})})
    est = NavLineEstimator(cfg)
    res = est.update(turned)  # the prediction is the robot's x axis; the rows now run at 60° to it
    assert res.left is None and res.right is None and res.status == "predicted" and est.last is None


def test_outer_rows_fallback_is_one_and_a_half_spacings(frames, rows_cfg):
    fr, _ = frames
    f = fr[0]
    keep = f.points[:, 1] > -0.5
    hidden = replace(f, points=f.points[keep], beam_ns=f.beam_ns[keep], intensity=f.intensity[keep])
    outer = rows_cfg.model_copy(update={"split": rows_cfg.split.model_copy(update={"outer_rows": True})})
    res = NavLineEstimator(outer).update(hidden)
    assert res.status == "left-only" and res.left.b == pytest.approx(6.0, abs=0.15)  # the row beyond, at +6 m
    assert res.line.b == pytest.approx(res.left.b - 6.0 * np.hypot(1.0, res.left.k), abs=1e-9)
    assert abs(res.line.b) < 0.15


def test_rows_across_the_robot_are_a_headland_turn(frames, rows_cfg):
    from pomona.rows.lines import Line

    fr, _ = frames
    est = NavLineEstimator(rows_cfg)
    est.last, est.last_ns, est._moved_ns = Line(np.tan(np.radians(70)), 0.0), fr[1].stamp_ns, fr[1].stamp_ns
    res = est.update(fr[1])
    assert res.status == "turning" and res.line is None and est.last.k == pytest.approx(np.tan(np.radians(70)))


def test_the_ground_band_changes_nothing_the_rows_use(frames, rows_cfg):
    """Patchwork++ on the band within W_tr + 0.5 m of the predicted line gives the lines of the whole frame."""
    fr, _ = frames
    whole = rows_cfg.model_copy(update={"split": rows_cfg.split.model_copy(update={"ground_margin": None})})
    a, b = NavLineEstimator(rows_cfg).update(fr[0]), NavLineEstimator(whole).update(fr[0])
    assert a.counts["kept"] < b.counts["kept"]  # the band is smaller
    assert a.line.b == pytest.approx(b.line.b, abs=0.005) and a.line.k == pytest.approx(b.line.k, abs=0.001)
