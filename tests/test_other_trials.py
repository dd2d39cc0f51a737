"""Backgrounds from several trials of one session: the per-pixel vote, sizes, and the wiring."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from humantrack.errors import InputError, SequenceError
from humantrack.pipeline.trial_backgrounds import fit_to_size, open_other_trials
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.other_trials import TrialFrames, combine_trials, trial_support
from humantrack.silhouette.plate_free import plate_free_background

SIZE = (48, 64)


def _room(rng: np.random.Generator) -> np.ndarray:
    """A textured room: smooth shading plus per-pixel texture, 8-bit RGB."""
    rows, cols = np.mgrid[: SIZE[0], : SIZE[1]]
    base = 90 + 40 * np.sin(cols / 7.0)[..., None] + 30 * np.cos(rows / 5.0)[..., None]
    texture = rng.integers(-25, 26, size=(*SIZE, 3))
    return np.clip(base + texture, 0, 255).astype(np.float64)


def _trial(room, box, frames, rng, gain=1.0, arriving=0):
    """A person (a flat warm rectangle, swaying one pixel) standing still at ``box``, with
    sensor noise, the whole trial brightened by ``gain``; for the first ``arriving`` frames
    they are still walking in, at the top right, and leave ``box`` bare."""
    out = []
    for t in range(frames):
        r0, r1, c0, c1 = box if t >= arriving else W
        img = room.copy()
        shift = t % 2
        img[r0:r1, c0 + shift : c1 + shift] = (200.0, 150.0, 120.0)
        img = img * gain + rng.normal(0.0, 1.5, img.shape)
        out.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    return np.stack(out)


def _person_mask(box):
    mask = np.zeros(SIZE, bool)
    r0, r1, c0, c1 = box
    mask[r0:r1, c0 : c1 + 1] = True
    return mask


A, B, W = (8, 40, 6, 18), (10, 42, 40, 52), (0, 20, 24, 34)


@pytest.fixture(scope="module")
def two_trials():
    rng = np.random.default_rng(3)
    room = _room(rng)
    config = SilhouetteConfig()
    first = _trial(room, A, 30, rng, arriving=4)
    second = _trial(room, B, 12, rng, gain=1.08)
    still = _trial(room, A, 30, rng)
    trials = [
        TrialFrames(plate_free_background(first, config), first, "balance"),
        TrialFrames(plate_free_background(second, config), second, "static"),
    ]
    return room, trials, TrialFrames(plate_free_background(still, config), still, "still")


def test_a_still_person_is_in_their_own_trials_background(two_trials):
    """The premise: a person who stands still for a whole trial is in its plate-free
    background (the module's reason to exist)."""
    room, _, still = two_trials
    own = still.background.model.means[0]
    wrong = np.abs(own - room).max(axis=2) > 30
    assert wrong[_person_mask(A)].mean() > 0.5


def test_the_other_trial_shows_the_room_where_the_person_stood_still(two_trials):
    """The person stands at A for 26 of the first trial's 30 frames, at B in all of the
    second's. Combined, the first trial's background is the room at A (seen in the second trial
    and in the first trial's first 4 frames) and at B (the first trial's own), within a few
    levels, after the second trial's 8 % brighter exposure is divided out; nothing is unknown
    and only pixels near A are taken over."""
    room, trials, _ = two_trials
    at_a = _person_mask(A)
    alone = trials[0].background
    # Alone, the trial's masked median gets half of A right and reports the rest unknown
    # (measured: 46 % unknown, 95th percentile 63 levels off).
    assert alone.unknown[at_a].mean() > 0.3
    assert np.percentile(np.abs(alone.model.means[0] - room).max(axis=2)[at_a], 95) > 30
    combined = combine_trials(trials)
    diff = np.abs(combined.model.means[0] - room).max(axis=2)
    assert np.percentile(diff[at_a], 95) < 8.0
    assert np.percentile(diff, 99) < 8.0
    assert not combined.unknown.any()
    taken = combined.relabelled
    assert taken[at_a].mean() > 0.3
    assert not taken[_person_mask(B)].any()
    assert combined.method == "masked median of 2 trials"
    assert combined.frames == 42
    assert "taken from another trial" in combined.summary()


def test_one_trial_is_its_own_background(two_trials):
    _, trials, _ = two_trials
    assert combine_trials(trials[:1]) is trials[0].background


def test_a_tie_keeps_the_tracked_trials_own_background(two_trials):
    """A person still at A through the whole tracked trial, and at B through the other: at A
    each trial sees only its own candidate, a tie, and the tracked trial's own is kept (no
    guess against its evidence) wherever its frames show it; B is the tracked trial's room,
    as alone."""
    room, trials, still = two_trials
    combined = combine_trials([still, trials[1]])
    own = still.background.model.means[0]
    at_a = _person_mask(A)
    kept = np.all(combined.model.means[0] == own, axis=2)
    assert kept[at_a].mean() > 0.5
    # Where the tracked trial's own candidate is seen in no trial at all (a relabelled colour
    # no frame shows), the room seen in the other trial wins: never further from the room.
    diff = np.abs(combined.model.means[0] - room).max(axis=2)
    assert np.all(diff[at_a & ~kept] < 8.0)
    assert np.percentile(diff[_person_mask(B)], 95) < 8.0


def test_a_pixel_no_trial_shows_stably_is_unknown(two_trials):
    """Where every frame of every trial differs (random colours), no candidate is seen."""
    _, trials, _ = two_trials
    rng = np.random.default_rng(0)
    noisy = []
    for t in trials:
        frames = t.frames.copy()
        frames[:, :4, :4] = rng.integers(0, 256, size=(len(frames), 4, 4, 3), dtype=np.uint8)
        noisy.append(dataclasses.replace(t, frames=frames))
    combined = combine_trials(noisy)
    assert combined.unknown[:4, :4].mean() > 0.8
    assert combined.unknown[8:, 8:].mean() < 0.01


def test_trial_support_against_a_numpy_count():
    rng = np.random.default_rng(1)
    frames = rng.integers(0, 256, size=(6, 5, 7, 3), dtype=np.uint8)
    candidate = frames[2].astype(np.float64) + 3.0
    gains = np.ones((6, 3))
    tol = np.full((5, 7), 4.0)
    expected = np.mean(
        [np.abs(f.astype(np.float64) - candidate).max(axis=2) <= 4.0 for f in frames], axis=0
    )
    np.testing.assert_allclose(trial_support(frames, gains, candidate, tol), expected)


def test_match_counts_kernel_matches_py_func_and_the_numpy_expression():
    """The kernel counts as ``np.abs(apply_gains(f, g) - candidate).max(axis=2) <= tol`` does
    in float32, with gains that change levels and a NaN candidate pixel (never a match)."""
    from humantrack.silhouette import _other_trials_kernels as KT
    from humantrack.silhouette.exposure import apply_gains, gain_table

    rng = np.random.default_rng(2)
    frames = rng.integers(0, 256, size=(7, 9, 11, 3), dtype=np.uint8)
    gains = rng.uniform(0.9, 1.1, (7, 3))
    gains[0] = 1.0
    candidate = (frames[3].astype(np.float64) + rng.uniform(-6, 6, (9, 11, 3))).astype(np.float32)
    candidate[0, 0, 1] = np.nan
    tol = rng.uniform(2.0, 8.0, (9, 11)).astype(np.float32)
    expected = np.zeros((9, 11), np.int32)
    for f, g in zip(frames, gains, strict=True):
        level = apply_gains(f, g).astype(np.float32)
        expected += np.abs(level - candidate).max(axis=2) <= tol
    luts = np.stack([gain_table(g) for g in gains])
    fast, slow = np.empty((9, 11), np.int32), np.empty((9, 11), np.int32)
    KT._match_counts(frames, luts, candidate, tol, fast)
    KT._match_counts.py_func(frames, luts, candidate, tol, slow)
    np.testing.assert_array_equal(fast, expected)
    np.testing.assert_array_equal(slow, expected)
    assert fast[0, 0] == 0
    np.testing.assert_allclose(trial_support(frames, gains, candidate, tol), expected / 7)


def test_combine_trials_rejects_trials_of_another_size(two_trials):
    _, trials, _ = two_trials
    small = dataclasses.replace(trials[1], frames=trials[1].frames[:, :40])
    with pytest.raises(InputError, match="trial static"):
        combine_trials([trials[0], small])
    with pytest.raises(InputError, match="share"):
        combine_trials(trials, share=0.0)
    with pytest.raises(InputError, match="at least one trial"):
        combine_trials([])


def test_fit_to_size_crops_and_pads_on_the_right():
    frames = np.arange(2 * 4 * 5 * 3, dtype=np.uint8).reshape(2, 4, 5, 3)
    wider, padded = fit_to_size(frames, (7, 4))
    assert wider.shape == (2, 4, 7, 3)
    np.testing.assert_array_equal(wider[:, :, :5], frames)
    np.testing.assert_array_equal(wider[:, :, 6], frames[:, :, 4])
    assert padded[:, 5:].all() and not padded[:, :5].any()
    narrower, none = fit_to_size(frames, (3, 4))
    np.testing.assert_array_equal(narrower, frames[:, :, :3])
    assert not none.any()


def test_other_trials_must_be_filmed_by_the_same_cameras(tmp_path):
    """A folder that is no sequence, and a trial whose camera moved, each get one message
    naming the trial (and the camera)."""
    import shutil

    from track_helpers import small_sequence

    from humantrack.camera.calibration_io import read_calibration_toml, write_calibration_toml
    from humantrack.io.sequence import Sequence

    seq = Sequence(small_sequence())
    with pytest.raises(SequenceError, match="not found"):
        open_other_trials(seq, [str(tmp_path / "nowhere")])
    moved = tmp_path / "moved"
    shutil.copytree(seq.root, moved)
    cams = read_calibration_toml(moved / "calibration.toml")
    cams[1] = dataclasses.replace(cams[1], t=np.asarray(cams[1].t) + 50.0)
    write_calibration_toml(moved / "calibration.toml", cams)
    with pytest.raises(SequenceError, match="calibrated differently") as err:
        open_other_trials(seq, [str(moved)])
    assert cams[1].name in str(err.value)
    assert len(open_other_trials(seq, [str(seq.root)])) == 1
