"""The RGB-D target lock (seed 001 §2.2.3, §2.3.1–§2.3.2) with scripted parts on ray-cast frames: the position
from the elliptical-mask depth and the pinhole model, and every re-identification trigger — disappearance,
low score, sudden jump, occlusion — with acceptance, rejection and re-acquisition."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from pomona.errors import InputError
from pomona.follow.rgbd.box import Box
from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.depth import target_depth
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.follow.rgbd.lock import RgbdLock
from pomona.follow.rgbd.refine import occluded_share
from tests.follow.rgbd.synthetic_rgbd import (CAMERA, KHAKI, WHITE, FakeDetector, FakeEmbedder, FakeVerifier,
                                              ScriptedTracker, frame, front_point, grow, person, true_box)

DT = 1_000_000_000 // 15  # 15 Hz frames
POSE = np.zeros(3)


def config(**lock) -> RgbdFollowConfig:
    """The values the tests compute with, pinned: jump 0.3 m, 3 ReID samples, lost after 0.5 s without depth."""
    cfg = RgbdFollowConfig()
    pinned = dict(jump_distance=0.3, lost_after_s=0.5, learn_every=3, max_verify_s=2.0, reacquire_radius=1.5,
                  near_factor=2.0, search_radius=0.8, search_growth=0.5, search_max=2.5, velocity_smoothing_s=0.3)
    cfg.lock = cfg.lock.model_copy(update={**pinned, **lock})
    cfg.reid.samples, cfg.reid.enabled = 3, True
    cfg.tracker.min_score = 0.2
    cfg.refine.max_share, cfg.refine.occlusion_margin, cfg.refine.depth_smoothing_s = 0.25, 0.2, 0.4
    return cfg


def make(cfg=None, verifier="fake", embedder=None, keypoints=None, detector=None):
    tr = ScriptedTracker()
    ver = FakeVerifier() if verifier == "fake" else verifier
    lock = RgbdLock(CAMERA, cfg or config(), tr, ver, embedder or FakeEmbedder(), keypoints, detector)
    return lock, tr, ver


def scene(*people):
    """Frames of people ``(x, y[, label, shirt, trousers])`` and their true boxes by label."""
    solids = []
    for i, p in enumerate(people):
        x, y, *rest = p
        label = rest[0] if rest else i + 1
        kw = {} if len(rest) < 2 else dict(shirt=rest[1], trousers=rest[2])
        solids += person(x, y, label=label, **kw)
    return solids


def seen_y(labels, label: int, x_front: float = 3.35) -> float:
    """The lateral position the lock should report for a person: the box centre's ray on their front face
    (an off-axis person's box holds a sliver of their side too, so this is not quite their centre)."""
    return float(front_point(CAMERA, true_box(labels, label), x_front)[1])


def run(lock, tr, solids, n, t0, box_of=None, pose=POSE):
    """``n`` frames of a static scene from ``t0`` (ns); the tracker reports ``box_of(labels)`` (None: keep its box)."""
    out = []
    for k in range(n):
        f, labels = frame(solids, t0 + k * DT)
        if box_of is not None:
            tr.box = box_of(labels)
        out.append(lock.update(f, pose))
    return out


# ---------------------------------------------------------------- locking and the position

def test_start_locks_on_the_box_at_its_true_position():
    lock, tr, _ = make()
    f, labels = frame(person(3.5, 0.3))
    tb = true_box(labels, 1)
    lock.start(f, tb)
    assert lock.status == "locked" and tr.inits == [tb]
    st = lock.update(f, POSE)
    assert st.status == "locked" and st.box == tb
    truth = front_point(CAMERA, tb, 3.35)  # the box centre's ray on the worker's front face (x = 3.5 − 0.15)
    np.testing.assert_allclose(st.position, truth, atol=0.02)
    assert abs(st.position[0] - 3.35) < 0.02 and abs(st.position[1] - 0.3) < 0.02
    assert st.depth.depth == pytest.approx(float((truth - CAMERA.t) @ CAMERA.R[:, 2]), abs=0.02)  # optical z
    # the fixed frame: base_link at (1, 2) facing +y maps (x, y) to (1 − y, 2 + x)
    lock2, _, _ = make()
    lock2.start(f, tb)
    st2 = lock2.update(f, np.array([1.0, 2.0, np.pi / 2]))
    np.testing.assert_allclose(st2.position_fixed, [1.0 - st.position[1], 2.0 + st.position[0]], atol=1e-9)
    st3 = run(lock, tr, person(3.5, 0.3), 3, DT)[-1]  # standing still: velocity ≈ 0
    assert st3.status == "locked" and np.hypot(*st3.velocity) < 0.05


def test_a_loose_start_box_is_refined_to_the_body_and_the_tracker_restarted_on_it():
    lock, tr, _ = make()
    f, labels = frame(person(3.5, 0.3))
    tb = true_box(labels, 1)
    lock.start(f, grow(tb, 40, 30, 40, 30))
    st = lock.update(f, POSE)
    assert np.abs(np.array([st.box.x, st.box.y, st.box.w, st.box.h]) - [tb.x, tb.y, tb.w, tb.h]).max() <= 2
    assert len(tr.inits) == 2 and tr.inits[1] == st.box  # IoU 0.53 < 0.8: re-initialised on the fit


# ---------------------------------------------------------------- disappearance

@pytest.mark.parametrize("box, score, why", [(None, 0.0, "the tracker lost the target"),
                                             ("same", 0.1, "tracker score 0.10 < 0.2")])
def test_tracker_failure_or_low_score_is_a_disappearance(box, score, why):
    lock, tr, _ = make()
    solids = person(3.5, 0.0)
    f, labels = frame(solids)
    lock.start(f, true_box(labels, 1))
    run(lock, tr, solids, 3, 0)
    tr.box, tr.score = (None if box is None else tr.box), score
    st = run(lock, tr, solids, 1, 3 * DT)[0]
    assert st.status == "lost" and st.trigger == "disappearance"
    assert st.box is None and st.position is None
    assert any(why in e for e in st.events), st.events
    assert tr.resets == 1  # the tracker's filter is dropped (seed: not updated on a wrong target)


def test_no_depth_for_lost_after_s_is_a_disappearance_even_right_after_start():
    lock, tr, _ = make()
    f, labels = frame(person(3.5, 0.0))
    blind = RgbdFrame(0, f.rgb, np.zeros_like(f.depth))
    lock.start(blind, true_box(labels, 1))
    out = [lock.update(RgbdFrame(k * DT, f.rgb, np.zeros_like(f.depth)), POSE) for k in range(10)]  # 0 … 0.6 s
    assert all(st.position is None for st in out)
    # lost once more than 0.5 s passed since the first frame: frame 8 (0.533 s)
    assert [st.status for st in out] == ["locked"] * 8 + ["lost"] * 2
    assert out[8].trigger == "disappearance" and any("no valid depth" in e for e in out[8].events)


# ---------------------------------------------------------------- sudden jump

@pytest.mark.parametrize("accept, final", [(True, "locked"), (False, "lost")])
def test_a_jump_is_verified_then_accepted_or_rejected(accept, final):
    lock, tr, ver = make()
    solids = scene((3.5, 0.0), (3.5, -1.0, 2, WHITE, KHAKI))
    f, labels = frame(solids)
    lock.start(f, true_box(labels, 1))
    run(lock, tr, solids, 4, 0)
    n_learned = len(ver.learned)
    assert n_learned == 1  # frame 3 (learn_every 3), after its appearance check
    assert ver.calls == [(1, 2.0)]  # the drift check before learning: one embedding, leniently
    ver.calls.clear()
    ver.accept = accept
    out = run(lock, tr, solids, 3, 4 * DT, box_of=lambda lab: true_box(lab, 2))  # the box jumps 1 m onto the other
    assert [s.status for s in out] == ["verifying", "verifying", final]
    assert out[0].trigger == "jump" and any("sudden jump" in e for e in out[0].events)
    assert ver.calls == [(3, 1.0)]  # three samples, one decision
    assert len(ver.learned) == n_learned  # nothing learned while verifying
    if accept:
        assert any("re-identified" in e for e in out[-1].events)
        assert out[-1].position[1] == pytest.approx(seen_y(labels, 2), abs=0.01)
    else:
        assert out[-1].position is None and any("rejected" in e for e in out[-1].events)
        assert tr.resets == 1


def test_a_jump_without_an_appearance_model_is_a_loss():
    for ver in (FakeVerifier(ready=False), None):
        lock, tr, _ = make(verifier=ver)
        solids = scene((3.5, 0.0), (3.5, -1.0))
        f, labels = frame(solids)
        lock.start(f, true_box(labels, 1))
        run(lock, tr, solids, 2, 0)
        st = run(lock, tr, solids, 1, 2 * DT, box_of=lambda lab: true_box(lab, 2))[0]
        assert st.status == "lost" and st.trigger == "jump"
        assert any("no appearance model" in e for e in st.events)


def test_real_embedder_accepts_the_worker_and_rejects_the_distractor():
    pytest.importorskip("cv2", reason="needs pomona[rgbd] (OpenCV)")
    from pomona.follow.rgbd.embed import HueSatEmbedder
    from pomona.follow.rgbd.keypoints import DepthKeypointCheck
    from pomona.follow.rgbd.reid import ReidConfig, ReidVerifier

    for jump_to, final in (("distractor", "lost"), ("worker", "locked")):
        emb = HueSatEmbedder()
        ver = ReidVerifier(ReidConfig(min_similarity=0.9, samples=3, min_history=3), embedder=emb)
        lock, tr, _ = make(verifier=ver, embedder=emb, keypoints=DepthKeypointCheck())
        solids = scene((3.5, 0.0, 1), (3.5, -0.9, 2, WHITE, KHAKI))  # red / denim worker, white / khaki distractor
        f, labels = frame(solids)
        lock.start(f, true_box(labels, 1))
        run(lock, tr, solids, 9, 0)
        assert ver.ready() and len(ver.learned) == 3
        if jump_to == "distractor":
            out = run(lock, tr, solids, 3, 9 * DT, box_of=lambda lab: true_box(lab, 2))
        else:  # the worker steps 0.9 m aside between two frames
            moved = scene((3.5, 0.9, 1), (3.5, -0.9, 2, WHITE, KHAKI))
            out = run(lock, tr, moved, 3, 9 * DT, box_of=lambda lab: true_box(lab, 1))
        assert [s.status for s in out] == ["verifying", "verifying", final]
        d = float(out[-1].events[-1].split("distance ")[1].rstrip(")"))
        assert (d <= 0.1) if final == "locked" else (d > 0.1)  # 1 − cosine against the limit 1 − 0.9


# ---------------------------------------------------------------- occlusion

@lru_cache(maxsize=2)
def occlusion_run(reid: bool):
    """The worker stands at 4.5 m; a person in white steps in front of them at 2.6 m, 1 cm per frame, and stays."""
    cfg = config()
    cfg.reid.enabled = reid
    lock, tr, _ = make(cfg)
    base = person(4.5, 0.0)
    f, labels = frame(base)
    tb = true_box(labels, 1)
    lock.start(f, tb)
    rows = []
    for k in range(40):
        solids = base + person(2.6, min(-0.35 + 0.01 * k, 0.0), label=2, shirt=WHITE, trousers=KHAKI)
        f, labels = frame(solids, k * DT)
        tr.box = tb  # the tracker holds its box (a correlation filter drifts onto the occluder later)
        st = lock.update(f, POSE)
        rows.append((st, target_depth(f.depth, tb).depth, occluded_share(f.depth, tb, 3.75)))
        if st.status == "lost":
            break
    return rows


def test_an_occluder_sliding_in_front_is_a_loss_before_the_position_moves():
    rows = occlusion_run(reid=True)
    st, median, share = rows[-1]
    k = len(rows) - 1
    assert st.status == "lost" and st.trigger == "occlusion" and any("occlusion" in e for e in st.events)
    assert share > 0.25 and 5 < k < 39
    # until then the position stayed on the worker's front face (x = 4.35), and even on the frame of the loss
    # the masked median was still the worker's: the position had not moved onto the occluder (x = 2.45)
    assert all(abs(s.position[0] - 4.35) < 0.05 for s, _, _ in rows[:-1])
    assert median == pytest.approx(3.75, abs=0.1)
    # the tracker alone would have moved: the same walk without ReID ends on the occluder (next test), and the
    # first frame whose median is the occluder's comes after the loss
    moved = [i for i, (_, m, _) in enumerate(occlusion_run(reid=False)) if m < 3.0]
    assert moved and moved[0] > k


def test_without_reid_the_position_slides_onto_the_occluder():
    """The tracker alone (Table 4's DiMP row): no occlusion trigger, the masked median ends on the occluder."""
    rows = occlusion_run(reid=False)
    assert all(s.status == "locked" for s, _, _ in rows)
    xs = np.array([s.position[0] for s, _, _ in rows])
    assert abs(xs[0] - 4.35) < 0.05 and abs(xs[-1] - 2.45) < 0.05


@pytest.mark.parametrize("speed", [0.5, 1.0, 1.6])
def test_closing_in_on_the_worker_is_not_an_occlusion(speed):
    """The robot closes in on a standing worker (or the worker walks back) at up to 1.6 m/s: the target's own
    pixels get nearer every frame, which a lagging reference depth would take for an occluder (review finding:
    an 0.4 s average lost the lock within 3–21 frames). The predicted depth keeps it locked all the way."""
    lock, tr, _ = make(config())
    x0 = 5.0
    f, labels = frame(person(x0, 0.0))
    lock.start(f, true_box(labels, 1))
    for k in range(1, 30):
        x = x0 - speed * k / 15
        f, labels = frame(person(x, 0.0), k * DT)
        tr.box = true_box(labels, 1)
        st = lock.update(f, POSE)
        assert st.status == "locked", (k, st.events)
        assert abs(st.position[0] - (x - 0.15)) < 0.05  # the front face


def test_a_box_that_stops_looking_like_the_target_is_re_identified():
    """The tracker slides onto something at the target's depth (a crate pushed in right in front of the worker,
    follow-rgbd-similar at 6.9 s): no jump, no occlusion. The appearance check on the learning frames (every
    ``learn_every``) fails ``drift_checks`` times in a row → verifying, trigger "drift"; nothing is learned from
    the failing boxes."""
    lock, tr, ver = make()
    solids = person(3.5, 0.0)
    f, labels = frame(solids)
    lock.start(f, true_box(labels, 1))
    run(lock, tr, solids, 6, 0)  # checks at frames 3 and 6 pass: two embeddings learned
    assert len(ver.learned) == 2
    ver.accept = False
    out = run(lock, tr, solids, 6, 6 * DT)  # checks at frames 9 and 12 fail
    assert [s.status for s in out] == ["locked"] * 5 + ["verifying"]
    assert out[-1].trigger == "drift" and any("no longer looks like the target" in e for e in out[-1].events)
    assert len(ver.learned) == 2


# ---------------------------------------------------------------- re-acquisition

def lose(lock, tr, solids):
    f, labels = frame(solids)
    lock.start(f, true_box(labels, 1))
    run(lock, tr, solids, 3, 0)
    tr.box = None
    assert run(lock, tr, solids, 1, 3 * DT)[0].status == "lost"


def test_reacquisition_needs_samples_accepted_frames_in_a_row_at_one_place():
    det = FakeDetector()
    lock, tr, ver = make(detector=det)
    solids = scene((3.5, 0.0), (3.5, -1.2, 2, WHITE, KHAKI))
    f, labels = frame(solids)
    box_a, box_b = true_box(labels, 1), true_box(labels, 2)
    lose(lock, tr, solids)
    ver.calls.clear()  # (the drift checks while it was locked)
    det.boxes = [box_a]
    out = run(lock, tr, solids, 3, 4 * DT)
    assert [s.status for s in out] == ["lost", "lost", "locked"]
    assert out[-1].trigger == "reappearance" and any("re-identified and relocked" in e for e in out[-1].events)
    assert tr.inits[-1] == box_a and out[-1].position[1] == pytest.approx(seen_y(labels, 1), abs=0.01)
    assert [c[1] for c in ver.calls] == [2.0, 2.0, 2.0]  # where the target should be: near_factor

    # a rejection in between restarts the count
    lock, tr, ver = make(detector=det)
    lose(lock, tr, solids)
    ver.calls.clear()
    ver.accept = lambda n: n != 2
    out = run(lock, tr, solids, 5, 4 * DT)
    assert [s.status for s in out] == ["lost"] * 4 + ["locked"]

    # so does a candidate at another place: A, A, then B (1.2 m away, not near the prediction) three times
    lock, tr, ver = make(detector=det)
    lose(lock, tr, solids)
    ver.calls.clear()
    seq = [[box_a], [box_a], [box_b], [box_b], [box_b]]
    out = []
    for k, boxes in enumerate(seq):
        det.boxes = boxes
        out += run(lock, tr, solids, 1, (4 + k) * DT)
    assert [s.status for s in out] == ["lost"] * 4 + ["locked"]
    assert out[-1].position[1] == pytest.approx(seen_y(labels, 2), abs=0.01)
    assert [c[1] for c in ver.calls] == [2.0, 2.0, 1.0, 1.0, 1.0]


def test_without_reid_a_jump_is_ignored_and_the_nearest_detection_is_retaken():
    cfg = config(reacquire_radius=1.0)
    cfg.reid.enabled = False
    det = FakeDetector()
    lock, tr, ver = make(cfg, detector=det)
    solids = scene((3.5, 0.0), (3.5, -1.0))
    f, labels = frame(solids)
    lock.start(f, true_box(labels, 1))
    run(lock, tr, solids, 3, 0)
    st = run(lock, tr, solids, 1, 3 * DT, box_of=lambda lab: true_box(lab, 2))[0]
    assert st.status == "locked" and st.position[1] == pytest.approx(seen_y(labels, 2), abs=0.01)  # jumped, unchecked
    assert ver.calls == []

    lock, tr, ver = make(cfg, detector=det)
    lose(lock, tr, scene((3.5, 0.0)))  # the worker at y = 0, standing
    # the detector sees only a person at y = 1.6 (≈ 1.5 m away): beyond reacquire_radius 1 m, not taken
    other = scene((3.5, 0.3), (3.5, 1.6))
    f, labels = frame(other)
    det.boxes = [true_box(labels, 2)]
    assert run(lock, tr, other, 1, 4 * DT)[0].status == "lost"
    # with the worker back (0.3 m from where they were) too: the nearest is taken at once, whoever it is
    det.boxes = [true_box(labels, 2), true_box(labels, 1)]
    st = run(lock, tr, other, 1, 5 * DT)[0]
    assert st.status == "locked" and st.position[1] == pytest.approx(seen_y(labels, 1), abs=0.01)
    assert any("no re-identification" in e for e in st.events) and ver.calls == []
    assert tr.inits[-1] == true_box(labels, 1)


def test_without_an_appearance_model_only_where_the_target_should_be_is_retaken():
    det = FakeDetector()
    lock, tr, ver = make(verifier=FakeVerifier(ready=False), detector=det)
    solids = scene((3.5, 0.0), (3.5, 1.3))
    f, labels = frame(solids)
    lose(lock, tr, solids)
    det.boxes = [true_box(labels, 2)]  # 1.3 m away: within reacquire_radius 1.5 → taken, by position only
    st = run(lock, tr, solids, 1, 4 * DT)[0]
    assert st.status == "locked" and any("no appearance model yet" in e for e in st.events)
    # no position and no appearance model: nothing to tell the target by, so no one is taken
    lock, tr, ver = make(verifier=FakeVerifier(ready=False), detector=det)
    blind = RgbdFrame(0, f.rgb, np.zeros_like(f.depth))
    lock.start(blind, true_box(labels, 1))
    for k in range(9):
        lock.update(RgbdFrame(k * DT, f.rgb, np.zeros_like(f.depth)), POSE)
    assert lock.status == "lost" and lock.predicted(9 * DT) is None
    assert run(lock, tr, solids, 3, 9 * DT)[-1].status == "lost"


# ---------------------------------------------------------------- robustness and state

def test_all_zero_depth_does_not_crash_in_any_status():
    det = FakeDetector()
    lock, tr, _ = make(detector=det)
    f, labels = frame(person(3.5, 0.0))
    det.boxes = [true_box(labels, 1)]
    zero = np.zeros_like(f.depth)
    lock.start(f, true_box(labels, 1))
    lock.update(f, POSE)
    st = lock.update(RgbdFrame(DT, f.rgb, zero), POSE)
    assert st.status == "locked" and st.position is None and not st.depth.ok
    lock.tracker.box = None
    lock.update(RgbdFrame(2 * DT, f.rgb, zero), POSE)
    for k in range(3):  # lost: the detector's box has no depth, no candidate
        assert lock.update(RgbdFrame((3 + k) * DT, f.rgb, zero), POSE).status == "lost"


def test_input_errors():
    lock, tr, _ = make()
    f, labels = frame(person(3.5, 0.0))
    with pytest.raises(InputError, match="outside"):
        lock.start(f, Box(700, 500, 50, 80))
    assert lock.status == "none"
    small = RgbdFrame(0, f.rgb[:240], f.depth[:240])
    with pytest.raises(InputError, match="camera"):
        lock.start(small, true_box(labels, 1))
    lock.start(f, true_box(labels, 1))
    with pytest.raises(InputError, match="base_pose"):
        lock.update(f, np.array([0.0, np.nan, 0.0]))


def test_start_is_a_new_target():
    """After following someone at 5.5 m, a start on a worker at 2.5 m is not 'occluded' by the old depth."""
    lock, tr, ver = make()
    far = person(5.5, 0.0)
    f, labels = frame(far)
    lock.start(f, true_box(labels, 1))
    run(lock, tr, far, 6, 0)
    assert ver.resets == 1 and len(ver.learned) == 2
    near = person(2.5, 0.0)
    f, labels = frame(near, 6 * DT)
    lock.start(f, true_box(labels, 1))
    assert ver.resets == 2  # the online appearance model is the old target's: forgotten
    out = run(lock, tr, near, 3, 6 * DT)
    assert [s.status for s in out] == ["locked"] * 3
    assert out[0].position[0] == pytest.approx(2.35, abs=0.02) and np.hypot(*out[-1].velocity) < 0.05


def test_clock_reset_loses_the_target_but_keeps_where_and_who():
    det = FakeDetector()
    lock, tr, ver = make(detector=det)
    solids = person(3.5, 0.0)
    f, labels = frame(solids)
    lock.start(f, true_box(labels, 1))
    run(lock, tr, solids, 3, 0)
    assert lock.clock_reset(10 ** 9) == ["target lost (frame clock jump)"]
    assert lock.status == "lost" and ver.resets == 1  # only start's reset
    ver.calls.clear()
    det.boxes = [true_box(labels, 1)]
    out = run(lock, tr, solids, 3, 10 ** 9 + DT)
    assert [s.status for s in out] == ["lost", "lost", "locked"]
    assert [c[1] for c in ver.calls] == [2.0, 2.0, 2.0]  # still "where the target should be"
