"""The segment-length fit of a body made from a stature: on silhouettes drawn from a known
body (no studio rendering), at a known pose."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body.kinematics import lowest_points, rest_height
from humantrack.body.shape import shape_from_stature
from humantrack.camera import humaneva_like_rig
from humantrack.errors import InputError
from humantrack.render.rasterize import render_labels
from humantrack.tracking.auto_start import pose_state
from humantrack.tracking.length_fit import LENGTH_CHANGES, apply_length_changes, fit_lengths

RIG = humaneva_like_rig()


@pytest.mark.parametrize("change", list(LENGTH_CHANGES))
def test_every_change_keeps_the_rest_height(change):
    shape = shape_from_stature(1700.0)
    changed = apply_length_changes(shape, {change: 35.0})
    assert rest_height(changed) == pytest.approx(1700.0, abs=1e-6)
    assert not changed.allclose(shape)


def test_an_unknown_change_is_refused():
    with pytest.raises(InputError, match="unknown length change"):
        apply_length_changes(shape_from_stature(1700.0), {"neck": 10.0})


def test_the_fit_finds_longer_legs_and_arms():
    person = apply_length_changes(shape_from_stature(1700.0), {"legs": 60.0, "arms": 40.0})
    state = pose_state("walk_left_forward", yaw=0.4)
    state[2] -= lowest_points(state[None], person)[0]
    masks = [render_labels(state[None], person, cam, 1)[0] > 0 for cam in RIG]
    start = shape_from_stature(1700.0)
    placed = state.copy()
    placed[2] -= lowest_points(placed[None], start)[0]
    found = fit_lengths(placed, start, RIG, masks, scale=4)
    assert found.cost_after < found.cost_before
    legs = found.shape.thigh_length + found.shape.shin_length
    assert legs == pytest.approx(person.thigh_length + person.shin_length, abs=20.0)
    arms = found.shape.upper_arm_length + found.shape.lower_arm_length
    assert arms == pytest.approx(person.upper_arm_length + person.lower_arm_length, abs=25.0)
    assert rest_height(found.shape) == pytest.approx(1700.0, abs=1e-6)
    assert lowest_points(found.state[None], found.shape)[0] == pytest.approx(0.0, abs=1e-6)
