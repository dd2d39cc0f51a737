"""Segmentation scores and shadow rates on small masks counted by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from humantrack.metrics import (
    SegmentationScores,
    ShadowRates,
    segmentation_scores,
    shadow_rates,
)


def parse(rows: list[str], on: str = "#") -> np.ndarray:
    return np.array([[ch in on for ch in row] for row in rows])


def test_segmentation_scores_by_hand():
    predicted = parse(["##..", "###.", "...."])
    truth = parse([".##.", ".##.", ".#.."])
    # both: (0,1) (1,1) (1,2) -> tp 3; predicted only: (0,0) (1,0) -> fp 2;
    # true only: (0,2) (2,1) -> fn 2. precision 3/5, recall 3/5, F = 6 / (6 + 4) = 0.6
    s = segmentation_scores(predicted, truth)
    assert (s.tp, s.fp, s.fn) == (3, 2, 2)
    assert s.precision == pytest.approx(0.6) and s.recall == pytest.approx(0.6)
    assert s.f_measure == pytest.approx(0.6)


def test_segmentation_scores_unequal_precision_recall():
    predicted = parse(["#...", "...."])
    truth = parse(["###.", "#..."])
    # tp 1, fp 0, fn 3: precision 1, recall 1/4, F = 2 * 1 * 0.25 / 1.25 = 0.4 = 2 / (2 + 3)
    s = segmentation_scores(predicted, truth)
    assert (s.tp, s.fp, s.fn) == (1, 0, 3)
    assert (s.precision, s.recall) == (1.0, 0.25)
    assert s.f_measure == pytest.approx(0.4)


def test_segmentation_scores_empty_masks():
    empty = np.zeros((2, 3), bool)
    some = parse(["#..", "..."])
    assert segmentation_scores(empty, empty) == SegmentationScores(1.0, 1.0, 1.0, 0, 0, 0)
    assert segmentation_scores(empty, some) == SegmentationScores(0.0, 0.0, 0.0, 0, 0, 1)
    assert segmentation_scores(some, empty) == SegmentationScores(0.0, 0.0, 0.0, 0, 1, 0)
    assert segmentation_scores(some, some).f_measure == 1.0


def test_segmentation_from_counts_sums_frames():
    a = segmentation_scores(parse(["##"]), parse(["#."]))  # tp 1 fp 1 fn 0
    b = segmentation_scores(parse([".."]), parse(["##"]))  # tp 0 fp 0 fn 2
    total = SegmentationScores.from_counts(a.tp + b.tp, a.fp + b.fp, a.fn + b.fn)
    assert (total.precision, total.recall) == (0.5, pytest.approx(1 / 3))
    with pytest.raises(ValueError, match="counts >= 0"):
        SegmentationScores.from_counts(-1, 0, 0)


def test_shadow_rates_by_hand():
    # letters: O object, S shadow, . background; truth and prediction, 3 x 4
    truth = ["OOS.", "OOSS", "O..."]
    pred = ["OSS.", "O.SO", "OO.S"]
    truth_shadow = parse(truth, "S")
    truth_foreground = parse(truth, "OS")
    predicted_shadow = parse(pred, "S")
    predicted_foreground = parse(pred, "OS")
    # true shadow (0,2) (1,2) (1,3) predicted S S O: TP_S 2, FN_S 1
    # true object (0,0) (0,1) (1,0) (1,1) (2,0) predicted O S O . O:
    #   TP_F (object or shadow) 4, FN_F (background) 1, TPbar_F = 4 - 1 (the S) = 3
    # eta = 2 / 3, xi = 3 / 5. The false alarms (2,1) O and (2,3) S enter neither rate.
    r = shadow_rates(predicted_shadow, predicted_foreground, truth_shadow, truth_foreground)
    assert (r.tp_s, r.fn_s, r.tp_f, r.fn_f, r.tp_f_bar) == (2, 1, 4, 1, 3)
    assert r.detection_rate == pytest.approx(2 / 3)
    assert r.discrimination_rate == pytest.approx(3 / 5)


def test_shadow_outside_foreground_counts_as_shadow():
    # a predicted shadow pixel missing from the predicted foreground is still labelled shadow
    truth_shadow = parse(["#."])
    truth_foreground = parse(["##"])  # object at (0, 1)
    r = shadow_rates(parse(["##"]), parse([".."]), truth_shadow, truth_foreground)
    assert (r.tp_s, r.fn_s, r.tp_f, r.fn_f, r.tp_f_bar) == (1, 0, 1, 0, 0)
    assert (r.detection_rate, r.discrimination_rate) == (1.0, 0.0)


def test_shadow_rates_undefined_without_truth():
    empty = np.zeros((2, 2), bool)
    r = shadow_rates(empty, empty, empty, empty)
    assert math.isnan(r.detection_rate) and math.isnan(r.discrimination_rate)
    only_object = parse(["#.", ".."])
    r = shadow_rates(empty, only_object, empty, only_object)
    assert math.isnan(r.detection_rate) and r.discrimination_rate == 1.0
    with pytest.raises(ValueError, match="tp_f_bar <= tp_f"):
        ShadowRates.from_counts(1, 0, 1, 0, 2)


def test_errors():
    a = np.zeros((2, 3), bool)
    with pytest.raises(ValueError, match=r"truth: expected the shape of predicted \(2, 3\)"):
        segmentation_scores(a, np.zeros((3, 2), bool))
    with pytest.raises(ValueError, match="predicted: expected dtype bool, got uint8"):
        segmentation_scores(a.astype(np.uint8), a)
    with pytest.raises(ValueError, match=r"truth_shadow: expected a mask of shape \(H, W\)"):
        shadow_rates(a, a, a[None], a)
    with pytest.raises(
        ValueError, match="truth_foreground: expected the shape of predicted_shadow"
    ):
        shadow_rates(a, a, a, a[:, :2])


def test_pose_errors_on_hand_computed_markers():
    from humantrack.metrics import pose_error_2d, pose_error_3d, sequence_error

    truth = np.zeros((2, 3, 3))
    est = truth.copy()
    est[0, 0] = [3.0, 4.0, 0.0]  # frame 0: one marker 5 mm off, two exact -> mean 5/3
    est[1] += [0.0, 0.0, 2.0]  # frame 1: every marker 2 mm off -> mean 2
    np.testing.assert_allclose(pose_error_3d(est, truth), [5.0 / 3.0, 2.0])
    np.testing.assert_allclose(pose_error_2d(est[..., :2], truth[..., :2]), [5.0 / 3.0, 0.0])
    mean, std = sequence_error(pose_error_3d(est, truth))
    assert mean == pytest.approx((5.0 / 3.0 + 2.0) / 2.0) and std == pytest.approx(1.0 / 6.0)
    assert pose_error_3d(est[0], truth[0]).shape == (1,)
    with pytest.raises(ValueError, match="shapes differ"):
        pose_error_3d(est, truth[:, :2])
    with pytest.raises(ValueError, match=r"\(T, M, 3\)"):
        pose_error_3d(est[..., :2], truth[..., :2])


def test_limb_swaps_finds_a_crossed_leg_and_ignores_a_lost_arm():
    from humantrack.metrics import LIMB_MARKERS, limb_swaps

    rng = np.random.default_rng(0)
    truth = rng.normal(0.0, 10.0, (4, 15, 3))
    truth[:, [4, 5, 10, 11], 1] += 200.0  # left side at +y
    truth[:, [7, 8, 13, 14], 1] -= 200.0
    est = truth + rng.normal(0.0, 5.0, truth.shape)
    est[1, [10, 11]] = truth[1, [13, 14]] + 3.0  # frame 1: left leg on the right leg
    est[2, [4, 5]] += np.array([0.0, 0.0, 900.0])  # frame 2: left arm lost, far from both
    swaps = limb_swaps(est, truth)
    assert swaps.limbs == tuple(LIMB_MARKERS)
    np.testing.assert_array_equal(swaps.frames, [False, True, False, False])
    assert swaps.share == 0.25 and swaps.limb_share("leg_l") == 0.25
    assert swaps.limb_share("arm_l") == 0.0
    # a swap of both legs marks both
    est[3, [10, 11]], est[3, [13, 14]] = truth[3, [13, 14]], truth[3, [10, 11]]
    assert limb_swaps(est, truth).swapped[3].tolist() == [False, False, True, True]


def test_limb_swaps_rejects_a_limb_without_its_mirror():
    from humantrack.errors import InputError
    from humantrack.metrics import limb_swaps

    with pytest.raises(InputError, match="mirror"):
        limb_swaps(np.zeros((15, 3)), np.zeros((15, 3)), {"leg_l": (10, 11)})
    with pytest.raises(InputError, match="shapes differ"):
        limb_swaps(np.zeros((15, 3)), np.zeros((2, 15, 3)))
