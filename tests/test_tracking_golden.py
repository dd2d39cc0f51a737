"""Golden test: the paper's configuration tracks a short studio clip within a stated bound.

The studio renders a capsule person from motion capture (not the tracker's cone model), with
shadows, sensor noise and video compression; the tracker sees only the improved silhouettes.
"""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body.layout import dof_index
from humantrack.config import METHOD4
from humantrack.io.sequence import Sequence
from humantrack.jobs.experiment import (
    clip_silhouettes,
    paper_silhouette_config,
    subject_prior,
    track_clip,
)
from humantrack.jobs.studio import synthesize_default
from humantrack.likelihood.fusion import fuse_equal
from humantrack.likelihood.silhouette import view_costs
from humantrack.tracking.apf import APFConfig

FRAMES = 20


@pytest.fixture(scope="module")
def jog():
    folder = synthesize_default(None, clips=("jog",), max_frames=FRAMES, record=False)[0]
    seq = Sequence(folder)
    return seq, clip_silhouettes(seq, paper_silhouette_config(), 4)


def test_paper_configuration_tracks_the_studio_jog_within_bound(jog):
    seq, sils = jog
    states, errors = track_clip(
        seq, sils["improved"], "equal", 0, APFConfig(), 4, None, sils["improved_first"][0]
    )
    assert states.shape == (FRAMES, 32) and np.all(np.isfinite(states))
    # Measured (python, this machine; 8 ring points, the default): 45.9 mm for seed 0, 45-61 mm
    # over seeds 0-5 (16 points: 38-54); the old Sigma without the radius fit gave about 80 mm,
    # a lost track is well over 100.
    assert errors.mean() < 70.0, errors.round(1)
    again = track_clip(
        seq, sils["improved"], "equal", 0, APFConfig(), 4, None, sils["improved_first"][0]
    )[0]
    np.testing.assert_array_equal(states, again)  # one seed, bit-identical


def test_method4_search_tracks_the_studio_jog_within_a_tighter_bound(jog):
    seq, sils = jog
    states, errors = track_clip(
        seq, sils["improved"], METHOD4.fusion, 0, APFConfig(), 4, None, sils["improved_first"][0],
        search=METHOD4.search, prior=subject_prior("jog"),
    )  # fmt: skip
    assert states.shape == (FRAMES, 32) and np.all(np.isfinite(states))
    # Measured (2026-12-24, the refinement's steps growing on the entries it moves): 22.4, 23.4
    # and 23.9 mm for seeds 0-2 (22.8 and 25.5 for seeds 0-1 without the growth), where the
    # paper's filter gives 45-61; the bound fails when the search falls back to the paper's
    # accuracy.
    assert errors.mean() < 35.0, errors.round(1)


def test_likelihood_is_lowest_at_the_true_pose_on_a_studio_frame(jog):
    seq, sils = jog
    shape = seq.ground_truth_shape()
    frame = 10
    truth = seq.ground_truth_states()[1][frame]
    states = [truth.copy()]
    for name, delta in [
        ("root_tx", 80.0),
        ("root_ty", -80.0),
        ("root_tz", 60.0),
        ("root_yaw", np.deg2rad(40.0)),
        ("waist_flexion", np.deg2rad(30.0)),
        ("hip_l_flexion", np.deg2rad(40.0)),
        ("knee_r_flexion", np.deg2rad(50.0)),
        ("shoulder_r_abduction", np.deg2rad(60.0)),
        ("elbow_l_flexion", np.deg2rad(60.0)),
    ]:
        x = truth.copy()
        x[dof_index(name)] += delta
        states.append(x)
    fused = fuse_equal(view_costs(np.array(states), shape, seq.cameras, sils["improved"][frame], 4))
    assert np.all(fused[1:] > fused[0]), fused.round(4)
    # On the baseline silhouettes (with shadow) the raised elbow scored lower than the truth
    # (0.241 against 0.248): one reason method 1 drifts.
    base = fuse_equal(view_costs(np.array(states), shape, seq.cameras, sils["baseline"][frame], 4))
    assert np.all(base[1:-1] > base[0]), base.round(4)
