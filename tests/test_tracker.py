"""The body tracker: mechanics of the filter, fusion and seeds on model-rendered silhouettes.

These silhouettes are rendered from the tracker's own body model, so they test the machinery
(a tracker that can follow its own model), not accuracy on real-looking data: that is measured
on the studio by the paper's experiment.
"""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body.kinematics import markers
from humantrack.camera import humaneva_like_rig
from humantrack.likelihood.fusion import view_weights
from humantrack.metrics import pose_error_3d
from humantrack.render.rasterize import render_masks
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.tracker import BodyTracker, TrackerConfig

FRAMES = 8


@pytest.fixture(scope="module")
def walk(retargeted):
    clip = retargeted["walk"]
    cams = humaneva_like_rig()
    sils = [
        [render_masks(clip.states[t], clip.shape, c, 4)[0] for c in cams] for t in range(FRAMES)
    ]
    return clip, cams, sils


def run(walk, seed: int, fusion: str = "equal"):
    clip, cams, sils = walk
    config = TrackerConfig(apf=APFConfig(layers=3, particles=80), fusion=fusion)
    tracker = BodyTracker(clip.shape, cams, config, np.random.default_rng(seed))
    tracker.initialise(clip.states[0])
    return [tracker.step(s) for s in sils]


def test_tracker_follows_its_own_model(walk):
    clip = walk[0]
    est = run(walk, 0)
    err = pose_error_3d(
        markers(np.stack([e.state for e in est]), clip.shape),
        markers(clip.states[:FRAMES], clip.shape),
    )
    # Measured 23-32 mm mean over seeds 0-5 with 3 layers x 80 particles; a lost track is hundreds.
    assert err.mean() < 60.0, err


def test_same_seed_same_track_other_seed_other_track(walk):
    a, b, c = run(walk, 3), run(walk, 3), run(walk, 4)
    np.testing.assert_array_equal(np.stack([e.state for e in a]), np.stack([e.state for e in b]))
    assert not np.array_equal(np.stack([e.state for e in a]), np.stack([e.state for e in c]))


def test_equal_fusion_keeps_equal_weights(walk):
    for e in run(walk, 0, "equal"):
        np.testing.assert_allclose(e.theta, 0.25)


def test_adaptive_fusion_weights_next_frame_by_this_frames_errors(walk):
    est = run(walk, 0, "adaptive")
    np.testing.assert_allclose(est[0].theta, 0.25)  # the first frame is eq. 7
    for prev, cur in zip(est, est[1:], strict=False):
        np.testing.assert_allclose(cur.theta, view_weights(prev.view_costs))
        assert cur.theta.sum() == pytest.approx(1.0)


def test_step_before_initialise_is_refused(walk):
    clip, cams, sils = walk
    tracker = BodyTracker(clip.shape, cams, TrackerConfig(), np.random.default_rng(0))
    with pytest.raises(RuntimeError, match="initialise"):
        tracker.step(sils[0])
    with pytest.raises(ValueError, match="fusion"):
        TrackerConfig(fusion="best")


def test_state_dict_continues_bit_identically_with_the_fitted_body(walk):
    clip, cams, sils = walk
    config = TrackerConfig(apf=APFConfig(layers=2, particles=40))
    a = BodyTracker(clip.shape, cams, config, np.random.default_rng(5))
    a.initialise(clip.states[0])
    for s in sils[:3]:
        a.step(s)
    assert a.shape_fit is not None  # the first step fitted the radii
    saved = a.state_dict()
    b = BodyTracker(clip.shape, cams, config, np.random.default_rng(99))
    b.load_state_dict(saved)
    np.testing.assert_array_equal(b.shape.radii, a.shape.radii)
    for s in sils[3:6]:
        np.testing.assert_array_equal(a.step(s).state, b.step(s).state)


def test_velocity_prediction_moves_the_start_by_the_last_change(walk):
    clip, cams, sils = walk
    config = TrackerConfig(apf=APFConfig(layers=1, particles=30), velocity_gain=1.0)
    tracker = BodyTracker(clip.shape, cams, config, np.random.default_rng(0))
    tracker.initialise(clip.states[0])
    first = tracker.step(sils[0]).state
    np.testing.assert_allclose(tracker.velocity, first - clip.states[0])
    with pytest.raises(ValueError, match="velocity_gain"):
        TrackerConfig(velocity_gain=-1.0)


def test_ring_points_and_threads_are_checked_and_threads_do_not_change_results(walk):
    from humantrack.errors import InputError

    for bad in (2, 65, 8.0, True):
        with pytest.raises(InputError, match="ring_points"):
            TrackerConfig(ring_points=bad)
    with pytest.raises(InputError, match="threads"):
        TrackerConfig(threads="yes")
    clip, cams, sils = walk
    results = []
    for threads in (True, False):
        config = TrackerConfig(apf=APFConfig(layers=2, particles=80), threads=threads)
        tracker = BodyTracker(clip.shape, cams, config, np.random.default_rng(3))
        tracker.initialise(clip.states[0])
        results.append(np.stack([tracker.step(s).state for s in sils[:3]]))
    np.testing.assert_array_equal(results[0], results[1])  # threads split states, nothing else


def test_confidence_of_an_estimate():
    """The explained share is |M and S| / |S| per view, counted as the cost counts: 1 at the
    state the silhouettes were drawn from (same ring points), NaN in an empty view, left out
    of the fused share; with every view empty the share is 0 and the cost w_m2i (0.5)."""
    from humantrack.body import BodyShape
    from humantrack.tracking.auto_start import pose_state
    from humantrack.tracking.body_model import BodyTrackingModel
    from humantrack.tracking.tracker import FrameEstimate

    cams, shape = humaneva_like_rig(), BodyShape()
    state = pose_state("walk_left_forward", 0.4)
    state[2] = 1000.0
    sils = [render_masks(state, shape, c, 4)[0] for c in cams]
    model = BodyTrackingModel(shape, cams, scale=4)  # the rasteriser's 16 ring points
    model.set_frame(sils)
    np.testing.assert_array_equal(model.explained(state[None]), np.ones((1, 4)))
    sils[1] = np.zeros_like(sils[1])
    model.set_frame(sils)
    share = model.explained(state[None])[0]
    assert np.isnan(share[1]) and np.all(share[[0, 2, 3]] == 1.0)
    est = FrameEstimate(state, model.view_costs(state[None])[0], np.full(4, 0.25), None, share)
    assert est.explained_share == 1.0
    assert est.cost == pytest.approx(0.5 / 4)  # the empty view costs w_m2i, the others 0

    tracker = BodyTracker(shape, cams, TrackerConfig(apf=APFConfig(layers=2, particles=20)),
                          np.random.default_rng(0))  # fmt: skip
    tracker.initialise(state)
    blank = tracker.step([np.zeros_like(s) for s in sils])
    assert np.all(np.isnan(blank.explained)) and blank.explained_share == 0.0
    assert blank.cost == pytest.approx(0.5)


def _own_model_frames():
    from humantrack.body import BodyShape
    from humantrack.tracking.auto_start import pose_state

    cams, shape = humaneva_like_rig(), BodyShape()
    state = pose_state("standing", 0.4)
    state[2] = 1000.0
    full = [render_masks(state, shape, c, 1)[0] for c in cams]
    return cams, shape, state, full


def test_a_track_is_lost_after_lost_frames_doubtful_frames():
    """Silhouettes blanked in every view from frame 2 on: each blank frame is doubtful (cost
    0.5 > 0.35, share 0 < 0.55), so with lost_frames = 2 the track is lost from frame 3; a
    restart forgets the count and goes back to the body given (the radii fitted at the first
    frame are dropped), with no fit pending."""
    cams, shape, state, full = _own_model_frames()
    config = TrackerConfig(apf=APFConfig(layers=2, particles=20), lost_frames=2)
    tracker = BodyTracker(shape, cams, config, np.random.default_rng(0))
    tracker.initialise(state)
    blank = [np.zeros_like(m) for m in full]
    lost = [tracker.step(full if t < 2 else blank).lost for t in range(5)]
    assert lost == [False, False, False, True, True]
    assert not np.array_equal(tracker.shape.radii, shape.radii)  # fitted on frame 0
    tracker.restart(state)
    assert tracker.doubtful_run == 0 and tracker.shape is shape
    est = tracker.step(full)
    assert not est.lost and est.cost < 0.35
    assert tracker.shape is shape and tracker.state_dict()["doubtful_run"] == 0


def _stage_run(frames, on_lost, backoff=10):
    from humantrack.pipeline.runner import FramePacket
    from humantrack.pipeline.stages import TrackerStage

    cams, shape, state, _ = _own_model_frames()
    config = TrackerConfig(
        apf=APFConfig(layers=2, particles=20), lost_frames=2, restart_backoff=backoff
    )
    tracker = BodyTracker(shape, cams, config, np.random.default_rng(0))
    tracker.initialise(state)
    stage = TrackerStage(tracker, [c.name for c in cams], "improved", on_lost=on_lost)
    marks = []
    for t, masks in enumerate(frames):
        packet = FramePacket(index=t, data={"silhouettes": {
            c.name: {"improved": m} for c, m in zip(cams, masks, strict=True)}})  # fmt: skip
        stage.process(packet)
        est = packet.data["estimate"]
        marks.append(
            (est.lost, packet.data["restarted"], bool(packet.data.get("restart_rejected")))
        )
    return marks, tracker


def test_the_tracker_stage_keeps_a_restart_that_explains_the_frame_better():
    """The person jumps 600 mm between frames 0 and 1: the track is lost at frame 2, on_lost
    gives the new place, the frame tracked again from there explains the frame better, so the
    restart is kept (and the count starts again, so that frame is no longer lost)."""
    cams, shape, state, full = _own_model_frames()
    moved = state.copy()
    moved[0] += 600.0
    jumped = [render_masks(moved, shape, c, 1)[0] for c in cams]
    calls = []

    def on_lost(frame, masks):
        calls.append((frame, sum(int(m.sum()) for m in masks)))
        return moved

    marks, _ = _stage_run([full, jumped, jumped, jumped], on_lost)
    assert calls == [(2, sum(int(m.sum()) for m in jumped))]
    assert [m[:2] for m in marks] == [(False, False), (False, False), (False, True), (False, False)]


def test_the_tracker_stage_rejects_a_restart_that_explains_nothing_and_holds_off():
    """Blank silhouettes from frame 1: every pose costs the same there, so the restart at
    frame 2 is not kept (the frame stays lost, the tracker is put back as it was) and the
    next attempt waits restart_backoff = 2 more doubtful frames than lost_frames = 2: frames
    3-5 are doubtful but not lost, frame 6 is lost and tries again."""
    cams, shape, state, full = _own_model_frames()
    blank = [np.zeros_like(m) for m in full]
    calls = []

    def on_lost(frame, masks):
        calls.append(frame)
        return state

    marks, tracker = _stage_run([full] + [blank] * 6, on_lost, backoff=2)
    assert calls == [2, 6]
    assert [m[0] for m in marks] == [False, False, True, False, False, False, True]
    assert [m[2] for m in marks] == [False, False, True, False, False, False, True]
    assert not any(m[1] for m in marks)
    assert tracker.doubtful_run == -2
