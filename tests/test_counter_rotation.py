"""Counter-rotations of the pelvis and the torso, and the refinement's extra directions."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body.kinematics import forward_kinematics
from humantrack.body.layout import (
    DOF_NAMES,
    N_DOF,
    PARENTS,
    PART_NAMES,
    dof_index,
    lower_limits,
    upper_limits,
)
from humantrack.body.shape import shape_from_stature
from humantrack.errors import InputError
from humantrack.tracking.counter_rotation import (
    COUNTER_ROTATED,
    angular_jacobian,
    counter_rotations,
)
from humantrack.tracking.refine import refine_state


def _state(seed: int) -> np.ndarray:
    """A random pose well inside the joint limits."""
    rng = np.random.default_rng(seed)
    lo, hi = lower_limits(), upper_limits()
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    x = mid + 0.3 * np.minimum(half, 1.0) * rng.uniform(-1, 1, N_DOF)
    x[:3] = (10.0, -20.0, 950.0)
    return x


def _turn(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) between two stacks of rotation matrices (..., 3, 3), from the
    trace: an independent reference for the rotation vectors."""
    rel = np.einsum("...ij,...kj->...ik", b, a)
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return np.arccos(cos)


def _subtree(part: int) -> set[int]:
    out = {part}
    for p, parent in enumerate(PARENTS):
        if parent in out:
            out.add(p)
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_angular_jacobian_matches_the_turn_of_each_part(seed):
    x = _state(seed)
    jac = angular_jacobian(x)
    assert jac.shape == (len(PART_NAMES), 3, N_DOF)
    shape = shape_from_stature(1800.0)
    h = 1e-3
    for d in range(N_DOF):
        step = x.copy()
        step[d] += h
        turn = _turn(forward_kinematics(x, shape).rotations[0],
                     forward_kinematics(step, shape).rotations[0])  # fmt: skip
        np.testing.assert_allclose(np.linalg.norm(jac[:, :, d], axis=1) * h, turn, atol=2e-6)
    # a yaw of the root turns every part about one axis; a joint turns only its subtree
    yaw = jac[:, :, dof_index("root_yaw")]
    np.testing.assert_allclose(yaw, np.repeat(yaw[:1], len(PART_NAMES), axis=0), atol=1e-8)
    elbow = dof_index("elbow_l_flexion")
    inside = _subtree(PART_NAMES.index("lower_arm_l"))
    for p in range(len(PART_NAMES)):
        norm = np.linalg.norm(jac[p, :, elbow])
        assert (norm > 0.99) if p in inside else (norm < 1e-8), PART_NAMES[p]
    with pytest.raises(InputError):
        angular_jacobian(np.zeros(5))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_counter_rotation_turns_the_part_alone(seed):
    x = _state(seed)
    rows, lead = counter_rotations(x)
    assert rows.shape == (6, N_DOF) and lead.shape == (6,)
    np.testing.assert_array_equal(rows[np.arange(6), lead], 1.0)
    shape = shape_from_stature(1800.0)
    before = forward_kinematics(x, shape).rotations[0]
    names = [PART_NAMES.index(p) for p, _ in COUNTER_ROTATED.items() for _ in range(3)]
    for row, k, part in zip(rows, lead, names, strict=True):
        assert np.all(row[:3] == 0)  # no translation
        after = forward_kinematics(x + 0.005 * row, shape).rotations[0]
        turn = _turn(before, after)
        own = turn[part]
        assert own > 0.004, DOF_NAMES[k]
        others = np.delete(turn, part)
        # second order in the step: well under 5% of the part's own turn
        assert np.max(others) < 0.05 * own, (DOF_NAMES[k], np.max(others), own)
        # and far below what the lead entry alone does to the children
        alone = x.copy()
        alone[k] += 0.005
        plain = _turn(before, forward_kinematics(alone, shape).rotations[0])
        assert np.max(others) < 0.1 * np.max(np.delete(plain, part))


class Valley:
    """A narrow valley along entries a = b: cost ``((ya - yb)/eps)^2 + (ya + yb)^2 + |y|^2``."""

    def __init__(self, target: np.ndarray, a: int, b: int, eps: float) -> None:
        self.target, self.a, self.b, self.eps = target, a, b, eps
        self.lower, self.upper = lower_limits(), upper_limits()

    def log_likelihood(self, states: np.ndarray) -> np.ndarray:
        y = states - self.target
        across = (y[:, self.a] - y[:, self.b]) / self.eps
        along = y[:, self.a] + y[:, self.b]
        rest = np.delete(y, [self.a, self.b], axis=1)
        return -(across**2 + along**2 + np.sum(rest**2, axis=1))


def test_refinement_follows_a_given_direction_down_a_valley():
    a, b = dof_index("waist_flexion"), dof_index("neck_flexion")
    target = _state(3)
    model = Valley(target, a, b, eps=0.01)
    start = target.copy()
    start[a] += 0.4
    start[b] += 0.4
    steps = np.zeros(N_DOF)
    steps[[a, b]] = 0.05
    row = np.zeros(N_DOF)
    row[a] = row[b] = 1.0

    def along(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return row[None], np.array([a])

    def cost(x: np.ndarray) -> float:
        return float(-model.log_likelihood(x[None])[0])

    plain = refine_state(model, start[None], steps, 12, [np.arange(N_DOF)])
    guided = refine_state(model, start[None], steps, 12, [np.arange(N_DOF)], directions=along)
    assert cost(guided) <= cost(plain) <= cost(start)
    assert cost(guided) < 0.05 * cost(plain), (cost(plain), cost(guided))
    # with no direction that helps, the result is the plain one
    useless = refine_state(
        model, start[None], steps, 12, [np.arange(N_DOF)],
        directions=lambda x: (np.zeros((1, N_DOF)), np.array([a])),
    )  # fmt: skip
    np.testing.assert_array_equal(useless, plain)
