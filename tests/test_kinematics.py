"""Forward kinematics: the Numba kernel against its py_func and the NumPy reference; markers."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body import (
    MARKER_NAMES,
    N_DOF,
    BodyShape,
    _kinematics_kernels,
    forward_kinematics,
    lower_limits,
    markers,
    part_endpoints,
    upper_limits,
)
from humantrack.body._reference import forward_kinematics_reference
from humantrack.body.kinematics import _DOF_AXES, _PARENTS, _PART_DOFS
from humantrack.body.layout import DOFS, PART_NAMES, dof_index


def random_states(rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = lower_limits(), upper_limits()
    lo[:3], hi[:3] = -2000.0, 2000.0
    return rng.uniform(lo, hi, size=(n, N_DOF))


def test_kernel_matches_py_func_and_reference(rng):
    shape = BodyShape()
    x = random_states(rng, 64)
    offsets = np.ascontiguousarray(shape.cone_table().offsets)
    poses = forward_kinematics(x, shape)
    rot = np.empty_like(poses.rotations)
    org = np.empty_like(poses.origins)
    _kinematics_kernels._forward_kinematics.py_func(
        x, _PARENTS, offsets, _PART_DOFS, _DOF_AXES, rot, org
    )
    np.testing.assert_allclose(poses.rotations, rot, atol=1e-12)
    np.testing.assert_allclose(poses.origins, org, atol=1e-9)
    ref_rot, ref_org = forward_kinematics_reference(x, offsets)
    np.testing.assert_allclose(poses.rotations, ref_rot, atol=1e-12)
    np.testing.assert_allclose(poses.origins, ref_org, atol=1e-9)


def test_rotations_are_proper(rng):
    poses = forward_kinematics(random_states(rng, 32), BodyShape())
    r = poses.rotations.reshape(-1, 3, 3)
    np.testing.assert_allclose(
        r @ r.transpose(0, 2, 1), np.broadcast_to(np.eye(3), r.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)


def test_rest_pose_markers_are_the_documented_geometry():
    shape = BodyShape()
    m = dict(zip(MARKER_NAMES, markers(np.zeros(N_DOF), shape)[0], strict=True))
    # Pelvis marker = root; thorax straight above by the torso length; head top above that.
    np.testing.assert_allclose(m["pelvis"], 0.0)
    np.testing.assert_allclose(m["thorax"], [0, 0, shape.torso_length])
    np.testing.assert_allclose(m["head"], [0, 0, shape.torso_length + shape.head_length])
    # Left is +y, and the legs hang straight down with the documented lengths.
    assert m["hip_l"][1] > 0 > m["hip_r"][1]
    np.testing.assert_allclose(m["knee_l"] - m["hip_l"], [0, 0, -shape.thigh_length])
    np.testing.assert_allclose(m["ankle_l"] - m["knee_l"], [0, 0, -shape.shin_length])
    np.testing.assert_allclose(m["elbow_r"] - m["shoulder_r"], [0, 0, -shape.upper_arm_length])


@pytest.mark.parametrize("side", ["l", "r"])
def test_positive_angles_are_the_named_motions(side):
    """Flexion moves a limb forward (+x), abduction away from the midline, on both sides."""
    shape = BodyShape()
    rest = markers(np.zeros(N_DOF), shape)[0]
    idx = {n: i for i, n in enumerate(MARKER_NAMES)}
    lateral = 1.0 if side == "l" else -1.0

    def moved(dof: str, angle: float) -> np.ndarray:
        x = np.zeros(N_DOF)
        x[dof_index(dof)] = angle
        return markers(x, shape)[0]

    assert moved(f"hip_{side}_flexion", 0.5)[idx[f"knee_{side}"], 0] > 100
    assert moved(f"shoulder_{side}_flexion", 0.5)[idx[f"elbow_{side}"], 0] > 100
    assert lateral * (moved(f"hip_{side}_abduction", 0.5) - rest)[idx[f"knee_{side}"], 1] > 100
    assert (
        lateral * (moved(f"shoulder_{side}_abduction", 0.5) - rest)[idx[f"elbow_{side}"], 1] > 100
    )
    assert moved(f"knee_{side}_flexion", 0.5)[idx[f"ankle_{side}"], 0] < -100  # shin goes back
    assert moved(f"elbow_{side}_flexion", 0.5)[idx[f"wrist_{side}"], 0] > 50  # forearm forward
    # Internal rotation with a bent elbow swings the forearm towards the midline.
    x = np.zeros(N_DOF)
    x[dof_index(f"elbow_{side}_flexion")] = np.pi / 2
    base = markers(x, shape)[0]
    x[dof_index(f"shoulder_{side}_rotation")] = 0.5
    inner = markers(x, shape)[0]
    assert lateral * (inner - base)[idx[f"wrist_{side}"], 1] < -50


def test_limits_are_anatomical():
    for d in DOFS[6:]:
        assert d.kind == "rotation"
        assert d.lower < 0.0 < d.upper or d.lower <= 0.0 < d.upper, d.name
        assert np.rad2deg(d.upper - d.lower) <= 270.0, d.name
    knee = DOFS[dof_index("knee_l_flexion")]
    assert np.rad2deg(knee.lower) >= -10 and np.rad2deg(knee.upper) <= 170


def test_endpoints_and_markers_shapes(rng):
    shape = BodyShape()
    x = random_states(rng, 5)
    ends = part_endpoints(forward_kinematics(x, shape), shape)
    assert ends.shape == (5, len(PART_NAMES), 2, 3)
    lengths = np.linalg.norm(ends[:, :, 1] - ends[:, :, 0], axis=-1)
    assert np.allclose(lengths[:, PART_NAMES.index("thigh_l")], shape.thigh_length)
    assert markers(x, shape).shape == (5, len(MARKER_NAMES), 3)


def test_bad_states_are_named():
    with pytest.raises(ValueError, match=r"expected shape \(N, 32\)"):
        forward_kinematics(np.zeros((3, 31)), BodyShape())
    x = np.zeros((2, N_DOF))
    x[1, dof_index("knee_r_flexion")] = np.nan
    with pytest.raises(ValueError, match="row 1, entry knee_r_flexion"):
        forward_kinematics(x, BodyShape())


def test_shape_round_trips_through_dict():
    shape = BodyShape(thigh_length=401.5)
    assert BodyShape.from_dict(shape.to_dict()).allclose(shape)
    with pytest.raises(ValueError, match="thigh_length"):
        BodyShape(thigh_length=-1.0)


def test_small_batches_take_the_serial_kernel_and_agree(rng):
    shape = BodyShape()
    x = random_states(rng, 3)
    offsets = np.ascontiguousarray(shape.cone_table().offsets)
    poses = forward_kinematics(x, shape)
    ref_rot, ref_org = forward_kinematics_reference(x, offsets)
    np.testing.assert_allclose(poses.rotations, ref_rot, atol=1e-12)
    np.testing.assert_allclose(poses.origins, ref_org, atol=1e-9)
    big = forward_kinematics(np.repeat(x, 30, axis=0), shape)
    np.testing.assert_array_equal(big.origins[::30], poses.origins)
