"""Counter-rotations: turn one part while its children keep their orientation in the world.

The pelvis is short and sits between the thighs and the torso, so the silhouettes see little of
its orientation. A state whose pelvis is pitched forward by 0.6 rad, with the waist extended
and the hips flexed by as much, draws nearly the same body as the right one: the torso and the
thighs keep their place, and only the pelvis and the joints on it move. In the cost this is a
narrow curved valley. The diffusion and the refinement's coordinate steps leave it only slowly:
a step of the pelvis's pitch alone turns the whole body. The same holds for the torso, between
the head and the upper arms.

:func:`counter_rotations` gives, at a state, the directions along these valleys: for each of
the three rotation entries of the pelvis (root) and of the waist, a unit change of that entry
with the changes of the children's entries that cancel its turn of the children, to first
order. With these directions, :func:`~humantrack.tracking.refine.refine_state` can move the
pelvis or the torso alone. The directions follow from the kinematic tree alone (rotations do
not depend on the segment lengths); nothing is learned or tuned.

The directions are those of the linearised kinematics (the angular velocity of each part per
unit change of each entry, by central differences of :func:`~humantrack.body.kinematics.
forward_kinematics`). The idea of searching along a model's poorly constrained directions is
Sminchisescu and Triggs' covariance scaled sampling; here the directions come from the
kinematics rather than from the cost's Hessian.

References
----------
.. [1] C. Sminchisescu and B. Triggs, "Covariance scaled sampling for monocular 3D body
   tracking", CVPR 2001.
.. [2] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87, 2010
   (the kinematic tree and its Euler angles).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from humantrack.body.kinematics import forward_kinematics
from humantrack.body.layout import DOFS, N_DOF, PART_NAMES
from humantrack.body.shape import BodyShape, shape_from_stature
from humantrack.errors import InputError

__all__ = ["COUNTER_ROTATED", "angular_jacobian", "counter_rotations"]

#: Part turned -> children kept in their world orientation.
COUNTER_ROTATED: dict[str, tuple[str, ...]] = {
    "pelvis": ("torso", "thigh_l", "thigh_r"),
    "torso": ("head", "upper_arm_l", "upper_arm_r"),
}
_STEP = 1e-5  # central-difference step, rad


def _rotation_entries(part: str) -> np.ndarray:
    index = PART_NAMES.index(part)
    return np.array([d for d, s in enumerate(DOFS) if s.part == index and s.kind == "rotation"])


@cache
def _shape() -> BodyShape:
    """Any body: part rotations depend on the angles only."""
    return shape_from_stature(1700.0)


def angular_jacobian(state: np.ndarray) -> np.ndarray:
    """World angular velocity of every part per unit change of every state entry.

    Parameters
    ----------
    state : (D,) ndarray
        A body state (:mod:`humantrack.body.layout`).

    Returns
    -------
    (15, 3, D) ndarray
        ``J[p, :, d]``: the rotation vector (rad per rad, world axes) by which part ``p`` turns
        when entry ``d`` grows by one, to first order; zero for the translations.
    """
    x = np.asarray(state, dtype=np.float64)
    if x.shape != (N_DOF,) or not np.all(np.isfinite(x)):
        raise InputError(f"state: expected finite values of shape ({N_DOF},), found {x.shape}")
    batch = np.repeat(x[None], 2 * N_DOF, axis=0)
    batch[np.arange(N_DOF), np.arange(N_DOF)] += _STEP
    batch[N_DOF + np.arange(N_DOF), np.arange(N_DOF)] -= _STEP
    rot = forward_kinematics(batch, _shape()).rotations  # (2D, 15, 3, 3)
    plus, minus = rot[:N_DOF], rot[N_DOF:]
    # R+ R-^T = I + 2h [w]x to first order; read w off the skew part.
    rel = np.einsum("dpij,dpkj->dpik", plus, minus)
    w = 0.5 * np.stack(
        [rel[..., 2, 1] - rel[..., 1, 2], rel[..., 0, 2] - rel[..., 2, 0],
         rel[..., 1, 0] - rel[..., 0, 1]], axis=-1,
    ) / (2.0 * _STEP)  # fmt: skip
    return np.transpose(w, (1, 2, 0))


def counter_rotations(state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The counter-rotation directions at ``state``.

    Parameters
    ----------
    state : (D,) ndarray

    Returns
    -------
    directions : (V, D) ndarray
        One row per rotation entry of each part of :data:`COUNTER_ROTATED` (V = 6): 1 on that
        entry, and on each child's rotation entries the change that cancels the child's turn
        (least squares, so a child near gimbal lock gets the smallest such change); 0 elsewhere.
    lead : (V,) int ndarray
        The entry of each row that is 1 (its step sets the row's step in the refinement).
    """
    jac = angular_jacobian(state)
    rows, lead = [], []
    for part, children in COUNTER_ROTATED.items():
        for k in _rotation_entries(part):
            v = np.zeros(N_DOF)
            v[k] = 1.0
            for child in children:
                c = PART_NAMES.index(child)
                own = _rotation_entries(child)
                u = np.linalg.lstsq(jac[c][:, own], -jac[c][:, k], rcond=None)[0]
                v[own] = u
            rows.append(v)
            lead.append(k)
    return np.array(rows), np.array(lead, dtype=np.int64)
