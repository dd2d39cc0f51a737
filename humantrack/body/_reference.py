"""Plain NumPy reference of the body kinematics, for tests of the Numba kernels only.

Written independently of :mod:`humantrack.body._kinematics_kernels`: rotations from the matrix
form of Rodrigues' formula, ``I + sin(q) K + (1 - cos(q)) K^2``, on whole batches, read straight
from the :data:`~humantrack.body.layout.DOFS` table, and the tree walked with batched matrix
products.
"""

from __future__ import annotations

import numpy as np

from humantrack.body.layout import DOFS, PARENTS


def _batch_rotation(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about one unit ``axis`` (3,) by ``angles`` (N,)."""
    kx = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s = np.sin(angles)[:, None, None]
    c = np.cos(angles)[:, None, None]
    return np.eye(3) + s * kx + (1.0 - c) * (kx @ kx)


def forward_kinematics_reference(
    states: np.ndarray, offsets: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (N, 15, 3, 3) and origins (N, 15, 3) of every part, in world coordinates."""
    n = states.shape[0]
    local = np.tile(np.eye(3), (len(PARENTS), n, 1, 1))
    for d, spec in enumerate(DOFS):
        if spec.kind == "rotation":
            local[spec.part] = local[spec.part] @ _batch_rotation(np.array(spec.axis), states[:, d])
    rot = np.empty((n, len(PARENTS), 3, 3))
    org = np.empty((n, len(PARENTS), 3))
    for p, q in enumerate(PARENTS):
        if q < 0:
            rot[:, p] = local[p]
            org[:, p] = states[:, 0:3]
        else:
            rot[:, p] = rot[:, q] @ local[p]
            org[:, p] = org[:, q] + rot[:, q] @ offsets[p]
    return rot, org
