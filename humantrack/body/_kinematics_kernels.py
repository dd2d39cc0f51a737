"""Numba kernels of the body's forward kinematics (wrapped by :mod:`humantrack.body.kinematics`).

The kernels trust their inputs: shapes and dtypes are checked by the wrappers.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel


@kernel(inline="always")
def _axis_angle(ax: float, ay: float, az: float, q: float, out: np.ndarray) -> None:
    """Rotation matrix about the unit axis (ax, ay, az) by q radians, into ``out`` (3, 3)."""
    c = np.cos(q)
    s = np.sin(q)
    k = 1.0 - c
    out[0, 0] = c + ax * ax * k
    out[0, 1] = ax * ay * k - az * s
    out[0, 2] = ax * az * k + ay * s
    out[1, 0] = ay * ax * k + az * s
    out[1, 1] = c + ay * ay * k
    out[1, 2] = ay * az * k - ax * s
    out[2, 0] = az * ax * k - ay * s
    out[2, 1] = az * ay * k + ax * s
    out[2, 2] = c + az * az * k


@kernel(inline="always")
def _fk_state(
    n: int,
    states: np.ndarray,
    parents: np.ndarray,
    offsets: np.ndarray,
    part_dofs: np.ndarray,
    dof_axes: np.ndarray,
    out_rot: np.ndarray,
    out_org: np.ndarray,
) -> None:
    """Forward kinematics of state ``n`` of the batch (arguments as :func:`_forward_kinematics`)."""
    n_parts = parents.shape[0]
    local = np.empty((3, 3))
    step = np.empty((3, 3))
    tmp = np.empty((3, 3))
    for p in range(n_parts):
        # Local rotation: product of the part's axis-angle rotations, in order.
        for i in range(3):
            for j in range(3):
                local[i, j] = 1.0 if i == j else 0.0
        for k in range(part_dofs.shape[1]):
            d = part_dofs[p, k]
            if d < 0:
                break
            _axis_angle(dof_axes[d, 0], dof_axes[d, 1], dof_axes[d, 2], states[n, d], step)
            for i in range(3):
                for j in range(3):
                    tmp[i, j] = (
                        local[i, 0] * step[0, j]
                        + local[i, 1] * step[1, j]
                        + local[i, 2] * step[2, j]
                    )
            for i in range(3):
                for j in range(3):
                    local[i, j] = tmp[i, j]
        q = parents[p]
        if q < 0:
            for i in range(3):
                out_org[n, p, i] = states[n, i]
                for j in range(3):
                    out_rot[n, p, i, j] = local[i, j]
        else:
            for i in range(3):
                out_org[n, p, i] = (
                    out_org[n, q, i]
                    + out_rot[n, q, i, 0] * offsets[p, 0]
                    + out_rot[n, q, i, 1] * offsets[p, 1]
                    + out_rot[n, q, i, 2] * offsets[p, 2]
                )
                for j in range(3):
                    out_rot[n, p, i, j] = (
                        out_rot[n, q, i, 0] * local[0, j]
                        + out_rot[n, q, i, 1] * local[1, j]
                        + out_rot[n, q, i, 2] * local[2, j]
                    )


@kernel(parallel=True)
def _forward_kinematics(
    states: np.ndarray,
    parents: np.ndarray,
    offsets: np.ndarray,
    part_dofs: np.ndarray,
    dof_axes: np.ndarray,
    out_rot: np.ndarray,
    out_org: np.ndarray,
) -> None:
    """Batch forward kinematics, threaded over the states.

    states (N, D); parents (P,); offsets (P, 3); part_dofs (P, 3) state indices of each part's
    rotation DOFs in application order, -1 padded; dof_axes (D, 3); out_rot (N, P, 3, 3);
    out_org (N, P, 3). ``states[:, 0:3]`` is the root translation.
    """
    for n in nb.prange(states.shape[0]):
        _fk_state(n, states, parents, offsets, part_dofs, dof_axes, out_rot, out_org)


# A separate function, not ``njit(_forward_kinematics.py_func)``: two dispatchers of one Python
# function share Numba's cache entry, so the "serial" one could load the threaded machine code.
@kernel
def _forward_kinematics_serial(
    states: np.ndarray,
    parents: np.ndarray,
    offsets: np.ndarray,
    part_dofs: np.ndarray,
    dof_axes: np.ndarray,
    out_rot: np.ndarray,
    out_org: np.ndarray,
) -> None:
    """The same as :func:`_forward_kinematics` in one thread (small batches)."""
    for n in range(states.shape[0]):
        _fk_state(n, states, parents, offsets, part_dofs, dof_axes, out_rot, out_org)
