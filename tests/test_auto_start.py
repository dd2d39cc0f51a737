"""Automatic start (humantrack.tracking.auto_start) on the studio jog: position, orientation,
the start's 3-D error, and 30 frames tracked from it within a stated bound."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from humantrack.body.kinematics import markers, rest_height
from humantrack.body.layout import N_DOF, dof_index
from humantrack.io.sequence import Sequence
from humantrack.jobs.experiment import clip_silhouettes
from humantrack.jobs.studio import synthesize_default
from humantrack.metrics import pose_error_3d
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.auto_start import (
    AutoStartConfig,
    auto_start,
    default_shape,
    pose_state,
    rays_meeting_point,
    visual_hull,
)
from humantrack.tracking.tracker import BodyTracker, TrackerConfig

FRAMES = 30


@pytest.fixture(scope="module")
def jog():
    """30 studio jog frames in a folder of their own under the session's cache (the 5- and
    20-frame renderings of other modules stay as they are), with the improved silhouettes."""
    root = Path(os.environ["HUMANTRACK_CACHE"]) / "auto-start"
    folder = synthesize_default(root, clips=("jog",), max_frames=FRAMES, record=False)[0]
    seq = Sequence(folder)
    return seq, clip_silhouettes(seq, SilhouetteConfig(), 4)


@pytest.fixture(scope="module")
def found(jog):
    seq, sils = jog
    first = sils["improved_first"][0]
    return auto_start(seq.ground_truth_shape(), seq.cameras, first, 4, np.random.default_rng(0))


def _yaw_error_deg(a: float, b: float) -> float:
    return float(np.rad2deg(abs((a - b + np.pi) % (2 * np.pi) - np.pi)))


def test_visual_hull_places_the_person(jog):
    seq, sils = jog
    truth = seq.ground_truth_states()[1][0]
    hull = visual_hull(seq.cameras, sils["improved_first"][0])
    # Measured: 11 mm from the true pelvis on the ground plane, 1640 mm tall (the subject's
    # body stands 1619 mm at rest); the floor is at z = 0.
    assert np.linalg.norm(hull.centre[:2] - truth[:2]) < 100.0
    assert 1450.0 < hull.height < 1850.0
    assert abs(hull.floor_z) < 80.0
    meet = rays_meeting_point(seq.cameras, sils["improved_first"][0])
    assert np.linalg.norm(meet[:2] - truth[:2]) < 200.0


def test_auto_start_finds_position_orientation_and_pose(jog, found):
    seq, _ = jog
    truth = seq.ground_truth_states()[1][0]
    shape = seq.ground_truth_shape()
    yaw = dof_index("root_yaw")
    # Measured (seed 0): pelvis 35 mm from the truth, yaw 3 degrees off, 3-D error of the
    # start 59 mm (the truth start's first frame, after the filter: 9 mm).
    assert np.linalg.norm(found.state[:3] - truth[:3]) < 100.0
    assert _yaw_error_deg(found.state[yaw], truth[yaw]) < 30.0
    error = pose_error_3d(markers(found.state[None], shape), seq.ground_truth_joints()[1][:1])[0]
    assert error < 100.0, error
    assert -np.pi <= found.state[yaw] < np.pi
    assert found.candidates.shape[1] == N_DOF and found.cost == found.candidate_costs[0]
    assert found.shape.allclose(shape)


def test_automatic_start_tracks_the_jog_within_bound(jog, found):
    """30 frames from the automatic start, 3 layers x 100 particles (the paper's 5 x 200 in the
    docs/results.md's measurement)."""
    seq, sils = jog
    shape = seq.ground_truth_shape()
    config = TrackerConfig(apf=APFConfig(layers=3, particles=100), scale=4)
    tracker = BodyTracker(shape, seq.cameras, config, np.random.default_rng(0))
    tracker.initialise(found.state)
    states = [tracker.step(sils["improved_first"][0]).state]
    states += [tracker.step(frame).state for frame in sils["improved"][1:]]
    errors = pose_error_3d(markers(np.stack(states), shape), seq.ground_truth_joints()[1][:FRAMES])
    # Measured (this machine, seed 0): 59 mm at the start, 92 mm mean over the 30 frames,
    # 105 mm mean over the last 5 (the truth start with the paper's 5 x 200 particles: about
    # 55 mm mean); bounds with a margin of about 40%.
    assert errors.mean() < 130.0, errors.round(1)
    assert errors[-5:].mean() < 150.0, errors.round(1)


def test_default_shape_stands_at_the_stature():
    for stature in (1500.0, 1750.0, 1900.0):
        shape = default_shape(stature)
        assert rest_height(shape) == pytest.approx(stature, rel=1e-9)
    assert default_shape(1750.0).radii[0, 0] > default_shape(1500.0).radii[0, 0]


def test_same_generator_same_start_and_default_body(jog):
    seq, sils = jog
    first = sils["improved_first"][0]
    quick = AutoStartConfig(yaws=8, keep=1, refine_runs=1)
    a, b = (auto_start(None, seq.cameras, first, 4, np.random.default_rng(5), quick) for _ in "ab")
    np.testing.assert_array_equal(a.state, b.state)
    assert a.shape.allclose(default_shape(a.stature))


def test_no_person_cannot_be_started(jog):
    seq, _ = jog
    empty = [np.zeros((c.height, c.width), dtype=bool) for c in seq.cameras]
    with pytest.raises(ValueError, match="at least two"):
        auto_start(None, seq.cameras, empty, 4, np.random.default_rng(0))
    one = [m.copy() for m in empty]
    one[0][200:300, 300:340] = True
    with pytest.raises(ValueError, match="1 of 4 views"):
        auto_start(None, seq.cameras, one, 4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="rng"):
        auto_start(None, seq.cameras, empty, 4)


def test_pose_state_uses_the_layout():
    state = pose_state("arms_out", yaw=1.0)
    assert state[dof_index("root_yaw")] == 1.0
    assert state[dof_index("shoulder_l_abduction")] == pytest.approx(np.deg2rad(80.0))


@pytest.mark.slow
def test_track_without_any_ground_truth_start_resumes_identically(tmp_path):
    """`humantrack track` with neither states, shape nor init_joints.csv: default body from the
    hull; --resume rebuilds that body from start_shape.toml and continues bit-identically."""
    import shutil

    from track_helpers import TINY, small_sequence

    from humantrack.cli import main

    seq = tmp_path / "seq"
    shutil.copytree(small_sequence(), seq)
    (seq / "groundtruth" / "states.csv").unlink()
    (seq / "groundtruth" / "shape.toml").unlink()
    (seq / "init_joints.csv").unlink()
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert main(["track", str(seq), "--out", str(whole), "--no-record", *TINY]) == 0
    assert main(["track", str(seq), "--out", str(part), "--no-record", "--frames", "3", *TINY]) == 0
    resume = ["--resume", "--frames", "5", "--no-record", *TINY]
    assert main(["track", str(seq), "--out", str(part), *resume]) == 0
    for name in ("joints.csv", "poses.csv", "metrics.csv"):
        assert (whole / name).read_bytes() == (part / name).read_bytes(), name
