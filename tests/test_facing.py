"""The automatic start's evidence: the visual hull cut to the person (floor, other blobs) and the
facing decided by the walking direction or by the two facings' costs. On silhouettes drawn
from a known body (no studio rendering)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from humantrack.body.kinematics import lowest_points
from humantrack.body.layout import N_DOF
from humantrack.camera import humaneva_like_rig
from humantrack.errors import InputError
from humantrack.render.rasterize import render_labels
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.auto_start import (
    AutoStartConfig,
    _with_other_facing,
    auto_start,
    default_shape,
    hull_heading,
    pose_state,
)
from humantrack.tracking.facing import FacingChoice, facing_towards, walking_heading
from humantrack.tracking.hull import visual_hull

RIG = humaneva_like_rig()


def _masks(state: np.ndarray, stature: float) -> list[np.ndarray]:
    shape = default_shape(stature)
    state = state.copy()
    state[2] -= lowest_points(state[None], shape)[0]
    return [render_labels(state[None], shape, cam, 1)[0] > 0 for cam in RIG]


@pytest.fixture(scope="module")
def person():
    """A 1700 mm body standing at (200, -100) mm, facing 0.3 rad."""
    state = pose_state("standing", yaw=0.3)
    state[:2] = (200.0, -100.0)
    return _masks(state, 1700.0)


def _floor_patch(x0: float, x1: float, y0: float, y1: float) -> list[np.ndarray]:
    """Every view's mask of a floor rectangle (a cast shadow the silhouettes kept)."""
    corners = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    out = []
    for cam in RIG:
        mask = np.zeros((cam.height, cam.width), np.uint8)
        uv = np.rint(cam.project(corners)).astype(np.int32)
        cv2.fillConvexPoly(mask, uv, 1)
        out.append(mask > 0)
    return out


def test_another_blob_does_not_move_the_hulls_centre(person):
    child = pose_state("standing", yaw=2.0)
    child[:2] = (-900.0, 600.0)
    both = [a | b for a, b in zip(person, _masks(child, 1250.0), strict=True)]
    alone, hull = visual_hull(RIG, person), visual_hull(RIG, both)
    # The second person is a component of its own and is cut away; without the cut the pelvis
    # slice would take in the child's torso and head, 1.2 m away.
    assert hull.dropped > 100
    assert np.linalg.norm(hull.centre[:2] - alone.centre[:2]) < 20.0
    assert np.linalg.norm(hull.centre[:2] - (200.0, -100.0)) < 60.0
    assert abs(hull.height - alone.height) < 1.0


def test_a_shadow_on_the_floor_is_cut_at_the_floor(person):
    shadow = _floor_patch(200.0, 1400.0, -350.0, 150.0)
    masks = [a | b for a, b in zip(person, shadow, strict=True)]
    cut = visual_hull(RIG, masks)
    loose = visual_hull(RIG, masks, floor_z=None)
    assert cut.floor_z > -40.0 and cut.voxels[:, 2].min() >= 0.0
    assert loose.voxels[:, 2].min() < 0.0  # under the floor, voxels inside every silhouette
    assert abs(cut.height - visual_hull(RIG, person).height) <= 40.0


def test_the_walking_direction_from_the_hulls_centres():
    frames = np.arange(0, 13, 3)
    heading = np.deg2rad(30.0)
    rng = np.random.default_rng(0)
    centres = 20.0 * frames[:, None] * np.array([np.cos(heading), np.sin(heading)])
    centres += rng.normal(0.0, 10.0, centres.shape)
    found = walking_heading(frames, centres)
    assert found.heading == pytest.approx(heading, abs=np.deg2rad(5.0))
    assert found.distance_mm == pytest.approx(240.0, abs=10.0)
    assert found.words().startswith("the hull's centre moved 234 mm towards 29 deg over frames")
    still = walking_heading(frames, rng.normal(0.0, 10.0, centres.shape))
    assert still.heading is None and still.distance_mm < 150.0


def test_a_walking_heading_needs_two_frames():
    with pytest.raises(InputError, match=r"expected F >= 2 frames .* frames of shape \(1,\)"):
        walking_heading(np.array([0]), np.zeros((1, 2)))


def test_which_states_face_along_a_heading():
    states = np.stack([pose_state("standing", yaw=y) for y in np.deg2rad([0, 60, 100, 180, 300])])
    assert facing_towards(states, 0.0).tolist() == [True, True, False, False, True]
    assert facing_towards(states, np.pi).tolist() == [False, False, True, True, False]


def test_without_a_walking_direction_both_facings_are_refined():
    yaws = np.deg2rad([0.0, 15.0, 45.0, 180.0, 200.0])
    states = np.stack([pose_state("standing", yaw=y) for y in yaws])
    costs = np.array([0.10, 0.11, 0.12, 0.13, 0.125])
    # The three best distinct yaws all face within 90 degrees of 0: the best facing the other
    # way (200 degrees, cost 0.125) is added.
    assert _with_other_facing(states, costs, [0, 2]) == [0, 2, 4]
    assert _with_other_facing(states, costs, [0, 3]) == [0, 3]


def test_the_facing_says_what_it_was_decided_on():
    frames = np.arange(0, 13, 3)
    walk = walking_heading(frames, 25.0 * frames[:, None] * np.array([[0.0, -1.0]]))
    by_walk = FacingChoice("walking", -1.5, 0.2, None, None, walk)
    assert by_walk.words() == (
        "facing -86 deg, the walking direction: the hull's centre moved 300 mm towards -90 deg "
        "over frames 0-12"
    )
    by_cost = FacingChoice("cost", 0.0, 0.2, np.pi, 0.2125)
    assert by_cost.words() == (
        "facing 0 deg, the lower cost: cost 0.2000, while facing 180 deg costs 0.2125"
    )


@pytest.mark.slow
def test_the_walking_direction_turns_a_wrong_facing_round():
    """A body with its arms down and legs straight (front and back differ little) walking
    towards 29 degrees: from frame 0 alone the quick start faces it the wrong way (measured:
    -136 degrees, cost 0.0869 against 0.0902 facing 41 degrees); with the hull's motion over
    frames 0-12 it faces along the walk (45 degrees: only yaws within 30 degrees of the walk's
    direction are searched and refined)."""
    shape = default_shape(1700.0)
    yaw = 0.5
    frames = []
    for i in range(5):
        state = np.zeros(N_DOF)
        state[:2] = 60.0 * i * np.cos(yaw), 60.0 * i * np.sin(yaw)
        state[3] = yaw
        state[2] -= lowest_points(state[None], shape)[0]
        frames.append([render_labels(state[None], shape, cam, 1)[0] > 0 for cam in RIG])
    quick = AutoStartConfig(
        yaws=8, keep=2, refine_runs=1, refine=APFConfig(layers=2, particles=20), fit_radii=False
    )
    walking = hull_heading(RIG, [0, 3, 6, 9, 12], frames, quick)
    assert walking.heading == pytest.approx(yaw, abs=np.deg2rad(10.0))
    guess = auto_start(shape, RIG, frames[0], 4, np.random.default_rng(0), quick)
    found = auto_start(shape, RIG, frames[0], 4, np.random.default_rng(0), quick, walking=walking)
    assert np.cos(guess.state[3] - yaw) < 0.0 and guess.facing.evidence == "cost"
    assert np.cos(found.state[3] - yaw) > np.cos(np.deg2rad(45.0))
    assert found.facing.evidence == "walking"
    assert found.facing.words().startswith("facing 45 deg, the walking direction: the hull's")
