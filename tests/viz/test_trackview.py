"""The seed-002 tracking display: frames drawn where they should be, GIF/MP4/PNG files valid and streamed."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from pomona.errors import InputError
from pomona.tracking.counting import CountSnapshot
from pomona.tracking.pipeline import TrackFrame
from pomona.tracking.track import Track, TrackStatus
from pomona.types import LaserScan, Segments
from pomona.viz.trackview import (
    DETECTED_COLOUR,
    TrackView,
    ViewFrame,
    data_extent,
    render_frame_png,
    render_view,
    sector_extent,
    track_colour,
    view_recording,
)
from tests.conftest import REAL_DATA

S = 1_000_000_000
DT = S // 10
N_BEAMS = 541


def _scan(k: int = 0, person=(2.5, 0.0), radius: float = 0.2, wall: float = 6.0) -> LaserScan:
    """A 270° scan: a wall at ``wall`` m and a round 'person' of ``radius`` at ``person`` (scan frame)."""
    ang = np.linspace(-3 * np.pi / 4, 3 * np.pi / 4, N_BEAMS)
    r = np.full(N_BEAMS, wall)
    px, py = person
    # ray–circle intersection: |t u - p|² = radius²
    b = np.cos(ang) * px + np.sin(ang) * py
    disc = b**2 - (px**2 + py**2 - radius**2)
    hit = (disc > 0) & (b > 0)
    r[hit] = b[hit] - np.sqrt(disc[hit])
    return LaserScan(r, float(ang[0]), float(ang[1] - ang[0]), 0.05, 30.0, stamp_ns=k * DT)


def _segments(scan: LaserScan) -> Segments:
    """Split the scan's points into segments where neighbours are more than 0.3 m apart."""
    pts = scan.points()
    gaps = np.flatnonzero(np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.3) + 1
    return Segments(pts, scan.valid_indices(), np.concatenate(([0], gaps)), scan.stamp_ns, scan.frame_id)


def _track(tid: int, x: float, y: float, vx: float = 0.0, vy: float = 0.0, k: int = 0,
           status: TrackStatus = TrackStatus.CONFIRMED) -> Track:
    return Track(tid, np.array([x, y, vx, vy]), np.eye(4) * 0.01, status, 10, 0, 0, k * DT, k * DT)


def _frame(k: int, tracks: list[Track], detections=np.zeros((0, 3)), tracks_scan=None, present=None, unique=None) -> TrackFrame:
    n = sum(t.is_confirmed for t in tracks)
    counts = CountSnapshot(k * DT, n if present is None else present, n if unique is None else unique, 0, 0, 0, 0, 0)
    return TrackFrame(k * DT, "laser", np.asarray(detections, float).reshape(-1, 3), tracks,
                      tracks if tracks_scan is None else tracks_scan, counts)


def _walk(n: int, tid: int = 7):
    """``n`` frames of one person walking along y at x = 2.5 m, tracked as ``tid``."""
    for k in range(n):
        y = -1.0 + 0.1 * k
        scan = _scan(k, (2.5, y))
        yield ViewFrame(scan, _segments(scan), _frame(k, [_track(tid, 2.5, y, 0.0, 1.0, k)]), None, k)


def _near(img: np.ndarray, col_row: np.ndarray, colour, radius: int = 2, tol: float = 12.0) -> bool:
    """True when a pixel within ``radius`` of ``col_row`` has ``colour`` (RGB 0-1) within ``tol`` (0-255)."""
    c, r = np.round(col_row).astype(int)
    patch = img[max(r - radius, 0): r + radius + 1, max(c - radius, 0): c + radius + 1, :3].astype(float)
    want = np.array(to_rgb(colour)) * 255 if isinstance(colour, str) else np.asarray(colour, float)
    return bool((np.abs(patch - want).max(axis=-1) <= tol).any())


# ------------------------------------------------------------------ the frame


def test_box_is_drawn_in_the_track_colour_around_the_track():
    frames = list(_walk(5, tid=7))
    view = TrackView()
    for f in frames:
        view.update(f)
    img = view.render().copy()
    x, y = 2.5, -1.0 + 0.4
    h = view.box_size / 2
    colour = track_colour(7)
    edges = np.array([[x + h, y], [x - h, y], [x, y + h], [x, y - h]])  # the middles of the four sides
    for px in view.to_pixels(edges):
        assert _near(img, px, colour), f"no {colour} box edge at pixel {px}"
    # a box around another place is not there, and another id has another colour
    assert not _near(img, view.to_pixels([[x + h, y + 2.0]])[0], colour)
    assert track_colour(8) != colour


def test_no_tracks_no_box_colour():
    scan = _scan(0)
    view = TrackView()
    view.update(ViewFrame(scan, _segments(scan), _frame(0, [])))
    img = view.render()
    colours = {track_colour(i) for i in range(8)}
    rgb = img[..., :3].reshape(-1, 3).astype(int)
    for c in colours:
        want = (np.array(to_rgb(c)) * 255).round().astype(int)
        assert not (np.abs(rgb - want).max(axis=1) <= 3).any(), f"{c} drawn with no track"


def test_tentative_tracks_are_not_boxed():
    scan = _scan(0)
    t = _track(3, 2.5, 0.0, status=TrackStatus.TENTATIVE)
    view = TrackView()
    view.update(ViewFrame(scan, _segments(scan), _frame(0, [t])))
    img = view.render()
    assert not _near(img, view.to_pixels([[2.5 + view.box_size / 2, 0.0]])[0], track_colour(3))


def test_detected_segment_is_red_without_a_track_and_in_the_track_colour_with_one():
    scan = _scan(0, (2.5, 0.0))
    seg = _segments(scan)
    cen = seg.centroids()
    person = int(np.argmin(np.linalg.norm(cen - (2.3, 0.0), axis=1)))
    det = np.array([[cen[person, 0], cen[person, 1], 0.9]])
    first_point = seg.points[seg.starts[person]]
    for tracks, colour in (([], DETECTED_COLOUR), ([_track(2, 2.5, 0.0)], track_colour(2))):
        view = TrackView(show_detections=False)
        view.update(ViewFrame(scan, seg, _frame(0, tracks, det)))
        img = view.render()
        assert _near(img, view.to_pixels([first_point])[0], colour, tol=20), colour


def test_counts_and_ids_are_written():
    frames = list(_walk(3, tid=12))
    view = TrackView()
    for f in frames[:-1]:
        view.update(f)
    last = frames[-1]
    view.update(ViewFrame(last.scan, last.segments, _frame(2, last.frame.tracks, present=1, unique=4), None, 2))
    assert view._count_text.get_text() == "present 1    total 4"
    shown = [t.get_text() for t in view._labels if t.get_visible()]
    assert shown == ["12"]


def test_trail_is_kept_in_the_fixed_frame_and_drawn_in_the_scan_frame():
    """A robot turned by 90°: the fixed-frame walk along +y at x=0 is, in the scan frame, a walk along +x."""
    pose = np.array([0.0, 0.0, np.pi / 2])
    view = TrackView(extent=(-1.0, 5.0, -3.0, 3.0), orientation="right", trail_s=100.0)
    for k in range(21):
        yf = 2.0 + 0.1 * k  # fixed frame (0, yf) is scan frame (yf, 0)
        fixed = _track(5, 0.0, yf, 0.0, 1.0, k)
        in_scan = _track(5, yf, 0.0, 1.0, 0.0, k)
        scan = _scan(k, (yf, 0.0))
        view.update(ViewFrame(scan, Segments.empty(k * DT), _frame(k, [fixed], tracks_scan=[in_scan]), pose, k))
    img = view.render()
    c = np.array(to_rgb(track_colour(5))) * 255
    blend = 0.85 * c + 0.15 * 255  # the trail's alpha is 0.85 when fresh
    assert _near(img, view.to_pixels([[2.8, 0.0]])[0], blend, tol=25)  # on the trail, in the scan frame
    assert not _near(img, view.to_pixels([[0.0, 2.8]])[0], blend, tol=40)  # not where the fixed frame would put it


def test_trails_fade_out():
    view = TrackView(trail_s=0.5)
    frames = list(_walk(10, tid=4))
    for f in frames:
        view.update(f)
    assert set(view._trails) == {4} and len(view._trails[4]) == 6  # 0.5 s at 10 Hz, both ends included
    scan = _scan(30)
    view.update(ViewFrame(scan, _segments(scan), _frame(30, [])))  # the person left 2 s ago
    assert view._trails == {}


def test_extents():
    scan = _scan(0, wall=4.0)
    x0, x1, y0, y1 = sector_extent(scan, max_range=8.0, margin=0.0)
    assert x1 == pytest.approx(8.0) and y0 == pytest.approx(-8.0) and y1 == pytest.approx(8.0)
    assert x0 == pytest.approx(8.0 * np.cos(3 * np.pi / 4))
    x0, x1, y0, y1 = data_extent(scan, max_range=8.0, margin=0.0)
    assert x1 == pytest.approx(4.0, abs=0.05) and y1 == pytest.approx(4.0, abs=0.01)
    no_return = LaserScan(np.full(N_BEAMS, np.inf), scan.angle_min, scan.angle_increment, 0.05, 5.0)
    assert data_extent(no_return, margin=0.0)[1] == pytest.approx(5.0)  # open space out to range_max
    view = TrackView(extent=(0.0, 4.0, -1.0, 1.0))
    view.update(ViewFrame(scan, _segments(scan), _frame(0, [])))
    xl, yl = sorted(view.ax.get_xlim()), sorted(view.ax.get_ylim())
    assert xl[0] <= 0.0 and xl[1] >= 4.0 and yl[0] <= -1.0 and yl[1] >= 1.0  # widened, never cut
    with pytest.raises(ValueError):
        TrackView(extent="everything")


def test_empty_and_invalid_scans_draw():
    scan = LaserScan(np.full(N_BEAMS, np.nan), -2.0, 4.0 / N_BEAMS, 0.05, 30.0)
    view = TrackView()
    view.update(ViewFrame(scan, Segments.empty(), _frame(0, [])))
    assert view.render().shape == (480, 640, 4)


# ------------------------------------------------------------------ files


def test_gif_has_every_frame_written_and_shows_the_box(tmp_path):
    out = tmp_path / "view.gif"
    summary = render_view(_walk(7), out, fps=10)
    assert summary["frames"] == 7 and summary["size"] == (640, 480)
    view = TrackView()
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == 7 and im.size == (640, 480)
        durations = []
        for k, f in enumerate(_walk(7)):
            im.seek(k)
            durations.append(im.info["duration"])
            got = np.asarray(im.convert("RGB")).astype(int)
            view.update(f)
            want = view.render()[..., :3].astype(int)
            # each frame is written as the part that changed, with its own palette: composited,
            # the GIF shows every frame as drawn, up to the palette (no pixel off by more than 40/255)
            assert np.abs(got - want).max() <= 40, f"frame {k} differs from the drawing"
    assert sum(durations) == 700
    h = view.box_size / 2
    assert _near(got, view.to_pixels([[2.5 + h, -0.4]])[0], track_colour(7))


def test_gif_frames_show_what_vanished_vanish_and_keep_the_frame_rate(tmp_path):
    """A person appears, leaves, appears elsewhere: every GIF frame is the drawing (no stale box); 15 fps kept."""
    frames = []
    for k, where in enumerate([None, (2.5, 1.0), None, (1.5, -2.0), None, None]):
        scan = _scan(k, where or (9.0, 9.0))
        tracks = [] if where is None else [_track(1, *where, k=k)]
        frames.append(ViewFrame(scan, _segments(scan), _frame(k, tracks, present=len(tracks), unique=1), None, 0))
    out = tmp_path / "flicker.gif"
    render_view(frames, out, fps=15)
    view = TrackView()
    with Image.open(out) as im:
        assert im.n_frames == 6
        durations = []
        for k, f in enumerate(frames):
            im.seek(k)
            durations.append(im.info["duration"])
            view.update(f)
            assert np.abs(np.asarray(im.convert("RGB")).astype(int) - view.render()[..., :3]).max() <= 40, k
    assert sum(durations) == 400 and set(durations) == {60, 70}  # 6 frames at 15 fps, whole centiseconds


@pytest.mark.parametrize("every, max_frames, expected", [(2, None, 4), (1, 3, 3), (3, 2, 2)])
def test_every_and_max_frames(tmp_path, every, max_frames, expected):
    out = tmp_path / "v.gif"
    summary = render_view(_walk(7), out, every=every, max_frames=max_frames)
    with Image.open(out) as im:
        assert im.n_frames == summary["frames"] == expected


def test_frames_are_streamed_not_collected(tmp_path):
    pulled = 0

    def endless():
        nonlocal pulled
        for f in itertools.cycle(list(_walk(3))):
            pulled += 1
            yield f

    render_view(endless(), tmp_path / "v.gif", max_frames=4)
    assert pulled == 4


def test_mp4_is_valid(tmp_path):
    import imageio_ffmpeg

    out = tmp_path / "view.mp4"
    summary = render_view(_walk(12), out, fps=10)
    data = out.read_bytes()
    assert summary["frames"] == 12 and len(data) > 1000
    assert data[4:8] == b"ftyp"
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n == 12 and secs == pytest.approx(1.2, abs=0.05)


def test_png_still(tmp_path):
    frames = list(_walk(4))
    path = render_frame_png(frames[-1], tmp_path / "still.png", history=frames[:-1])
    with Image.open(path) as im:
        assert im.size == (640, 480)
        img = np.asarray(im.convert("RGB"))
    view = TrackView()
    for f in frames:
        view.update(f)
    assert _near(img, view.to_pixels([[2.5 + view.box_size / 2, -0.7]])[0], track_colour(7))
    summary = render_view(frames, tmp_path / "last.png")
    assert summary["frames"] == 4 and (tmp_path / "last.png").stat().st_size > 0


def test_clear_errors(tmp_path, monkeypatch):
    with pytest.raises(InputError, match=r"\.gif, \.mp4, \.png"):
        render_view(_walk(2), tmp_path / "view.avi")
    with pytest.raises(InputError, match="nothing to do"):
        render_view(_walk(2))
    with pytest.raises(InputError, match="folder does not exist"):
        render_view(_walk(2), tmp_path / "missing" / "view.gif")
    with pytest.raises(InputError, match="no frames"):
        render_view(iter(()), tmp_path / "none.gif")
    assert not (tmp_path / "none.gif").exists()
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(InputError, match="no display.*--out view.gif"):
        render_view(_walk(2), live=True)


def test_tuples_are_frames(tmp_path):
    frames = [(f.scan, f.segments, f.frame) for f in _walk(3)]
    assert render_view(frames, tmp_path / "t.gif")["frames"] == 3
    with pytest.raises(TypeError):
        render_view([object()], tmp_path / "t.gif")


# ------------------------------------------------------------------ recordings


@pytest.fixture(scope="module")
def kitchen(tmp_path_factory):
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    path = tmp_path_factory.mktemp("kitchen") / "kitchen.mcap"
    simulate(load_scenario("kitchen-counting"), 0, path, duration=3.0)
    return path


def test_view_recording_of_a_simulation(kitchen, tmp_path):
    from pomona.tracking.pipeline import PeopleTracker

    out = tmp_path / "kitchen.gif"
    tracker = PeopleTracker("legs")
    summary = view_recording(kitchen, tracker, out, every=2, max_frames=20, progress=False)
    assert summary["frames"] == 20 and summary["scans"] == 39  # stopped early: the rest is not read
    assert summary["topic"] == "/scan" and summary["frame"].startswith("scan frame")
    assert tracker.tracker.stats.scans == 39
    with Image.open(out) as im:
        assert im.n_frames == 20


@pytest.mark.real
@pytest.mark.slow
def test_view_recording_of_the_real_leg_tracker_demo(tmp_path):
    from pomona.tracking.pipeline import PeopleTracker

    bag = REAL_DATA / "leg_tracker" / "demos_demo_stationary_simple_environment.bag"
    if not bag.exists():
        pytest.skip(f"no real recording at {bag}")
    out = tmp_path / "demo.gif"
    summary = view_recording(bag, PeopleTracker("legs"), out, max_frames=60, progress=False)
    assert summary["frames"] == 60 and summary["counts"]["unique"] >= 1
    with Image.open(out) as im:
        assert im.n_frames == 60
        im.seek(59)
        last = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)
    boxed = [c for c in {track_colour(i) for i in range(8)}
             if (np.abs(last - (np.array(to_rgb(c)) * 255).round()).max(axis=1) <= 3).sum() > 20]
    assert boxed, "no track box in the last frame"


def test_make_view_frame_updates_the_tracker_once():
    from pomona.tracking.pipeline import PeopleTracker
    from pomona.viz.trackview import make_view_frame

    tracker = PeopleTracker("legs")
    scan = _scan(0)
    vf = make_view_frame(tracker, scan, index=3)
    assert tracker.tracker.stats.scans == 1 and vf.index == 3 and vf.pose is None
    assert len(vf.segments) == len(tracker.detector.segments(scan)) > 0
    assert vf.frame.stamp_ns == scan.stamp_ns


def test_view_recording_errors(tmp_path, kitchen):
    from pomona.tracking.pipeline import PeopleTracker

    with pytest.raises(InputError):
        view_recording(tmp_path / "missing.mcap", PeopleTracker("legs"), tmp_path / "v.gif", progress=False)
    with pytest.raises(InputError, match=r"\.gif, \.mp4, \.png"):
        view_recording(kitchen, PeopleTracker("legs"), tmp_path / "v.webm", progress=False)
    with pytest.raises(InputError, match="not both"):
        view_recording(kitchen, PeopleTracker("legs"), tmp_path / "v.gif", odom_topic="/odom", fixed_frame="odom",
                       progress=False)


def test_view_recording_with_odometry_poses(kitchen, tmp_path):
    from pomona.tracking.pipeline import PeopleTracker

    summary = view_recording(kitchen, PeopleTracker("legs"), tmp_path / "odom.png", odom_topic="/odom", max_frames=5,
                             progress=False)
    assert summary["frame"] == "fixed frame odom" and summary["frames"] == 5 and summary["no_pose"] == 0
    with Image.open(tmp_path / "odom.png") as im:
        assert im.size == (640, 480)
