"""Start from the first frame's 15 markers (humantrack.tracking.joints_start): the retargeting
fit on markers alone, the body measured from them, and each bad input with its own message."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body import BodyShape, lower_limits, markers, upper_limits
from humantrack.body.kinematics import rest_height
from humantrack.body.layout import dof_index
from humantrack.camera import humaneva_like_rig
from humantrack.errors import InputError
from humantrack.io.retarget import shape_from_markers, stature_from_markers
from humantrack.tracking.joints_start import joints_start

RIG = humaneva_like_rig()


def _pose() -> np.ndarray:
    """A jogging-like pose at the middle of the capture area, every joint bent."""
    x = np.zeros(len(lower_limits()))
    x[0:3] = [200.0, -150.0, 980.0]
    x[dof_index("root_yaw")] = 0.7
    for name, value in (
        ("hip_l_flexion", 0.5), ("hip_r_flexion", -0.3), ("knee_l_flexion", 0.6),
        ("knee_r_flexion", 0.9), ("shoulder_l_flexion", -0.4), ("shoulder_r_flexion", 0.5),
        ("shoulder_l_abduction", 0.3), ("shoulder_r_abduction", 0.25),
        ("elbow_l_flexion", 1.2), ("elbow_r_flexion", 0.9), ("waist_flexion", 0.15),
    ):  # fmt: skip
        x[dof_index(name)] = value
    return x


def _subject() -> BodyShape:
    """A body other than the default: longer legs, shorter arms."""
    base = BodyShape()
    return base.replace(
        thigh_length=460.0, shin_length=440.0, upper_arm_length=270.0, torso_length=500.0
    )


def test_fit_on_a_given_body_recovers_the_markers():
    shape = _subject()
    truth = markers(_pose()[None], shape)[0]
    found = joints_start(truth, RIG, shape)
    assert found.residuals.max() < 1.0, found.residuals
    assert not found.lengths_fitted and found.shape is shape
    assert np.all(found.state >= lower_limits()) and np.all(found.state <= upper_limits())
    np.testing.assert_allclose(found.state[:3], _pose()[:3], atol=2.0)
    assert found.views == ("C1", "C2", "C3", "C4")


def test_without_a_body_the_segment_lengths_come_from_the_markers():
    shape = _subject()
    truth = markers(_pose()[None], shape)[0]
    found = joints_start(truth, RIG)
    assert found.lengths_fitted
    for name in ("torso_length", "head_length", "upper_arm_length", "lower_arm_length",
                 "thigh_length", "shin_length"):  # fmt: skip
        assert getattr(found.shape, name) == pytest.approx(getattr(shape, name), abs=1e-6), name
    np.testing.assert_allclose(found.shape.hip_offset, shape.hip_offset, atol=1e-6)
    np.testing.assert_allclose(found.shape.shoulder_offset, shape.shoulder_offset, atol=1e-6)
    assert found.residuals.max() < 1.0, found.residuals
    # The stature sizes the radii; the chain's ankle term is Winter's, not this body's foot, so
    # it is near the body's rest height rather than equal to it.
    assert found.stature == found.marker_stature
    assert found.marker_stature == pytest.approx(rest_height(shape), rel=0.05)
    np.testing.assert_allclose(found.shape.radii, BodyShape.default_radii(found.stature))


def test_a_given_height_sizes_the_measured_body():
    truth = markers(_pose()[None], _subject())[0]
    found = joints_start(truth, RIG, height_mm=1700.0)
    assert found.stature == 1700.0 and found.marker_stature != 1700.0
    np.testing.assert_allclose(found.shape.radii, BodyShape.default_radii(1700.0))
    assert found.shape.thigh_length == pytest.approx(460.0, abs=1e-6)


def test_the_stature_does_not_depend_on_the_pose():
    shape = _subject()
    rest = np.zeros_like(_pose())
    rest[2] = 1000.0
    a = stature_from_markers(markers(rest[None], shape))
    b = stature_from_markers(markers(_pose()[None], shape))
    assert a == pytest.approx(b, abs=1e-6)
    assert shape_from_markers(markers(_pose()[None], shape)).thigh_length == pytest.approx(460.0)


def test_markers_that_are_not_finite():
    truth = markers(_pose()[None], BodyShape())[0]
    truth[2, 2] = np.nan
    with pytest.raises(InputError, match="expected finite marker coordinates, found nan") as exc:
        joints_start(truth, RIG, path="init_joints.csv")
    assert exc.value.field == "head_z" and exc.value.path.name == "init_joints.csv"


def test_markers_in_metres_give_an_impossible_height():
    truth = markers(_pose()[None], BodyShape())[0] / 1000.0
    with pytest.raises(InputError, match=r"standing height of 2 mm .* outside the 1200-2100 mm"):
        joints_start(truth, RIG, path="init_joints.csv")


def test_markers_outside_every_view():
    truth = markers(_pose()[None], BodyShape())[0] + np.array([0.0, 0.0, -50_000.0])
    with pytest.raises(InputError, match=r"no camera sees any of the markers \(pelvis at \(200, "):
        joints_start(truth, RIG, path="init_joints.csv")
