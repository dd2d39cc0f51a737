"""Forward kinematics of a batch of body states, and the 15 HumanEva virtual markers.

Implements the kinematic tree with Euler angles of the HumanEva baseline body model that the
paper's annealed particle filter fits (Liu et al., section II; Sigal et al. 2010, section 5). The
state layout and frames are documented in :mod:`humantrack.body.layout`.

The markers follow the HumanEva toolbox's ``@body_pose/error.m``: 15 virtual points built from
the 20 end points of 10 segments (pelvis = torso distal end; thorax = mean of torso proximal and
head proximal; head = head distal; shoulder = upper-arm proximal; elbow = mean of upper-arm distal
and lower-arm proximal; wrist = lower-arm distal; hip = thigh proximal; knee = mean of thigh distal
and shin proximal; ankle = shin distal).

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87, 2010.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from humantrack.body import _kinematics_kernels
from humantrack.body.layout import DOFS, MARKER_NAMES, N_DOF, N_PARTS, PARENTS, PART_NAMES
from humantrack.body.shape import BodyShape, cached_cone_table
from humantrack.errors import InputError

__all__ = [
    "PartPoses",
    "forward_kinematics",
    "part_endpoints",
    "markers_from_endpoints",
    "markers",
    "lowest_points",
    "rest_height",
    "MARKER_WEIGHTS",
]


class PartPoses(NamedTuple):
    """World pose of every part for a batch of states.

    Attributes
    ----------
    rotations : (N, 15, 3, 3) ndarray
        Part frame axes in world coordinates (columns are the part's x, y, z axes).
    origins : (N, 15, 3) ndarray
        Part frame origins (the joints), world mm.
    """

    rotations: np.ndarray
    origins: np.ndarray


def _dof_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    parents = np.array(PARENTS, dtype=np.int64)
    part_dofs = -np.ones((N_PARTS, 3), dtype=np.int64)
    counts = np.zeros(N_PARTS, dtype=np.int64)
    axes = np.zeros((N_DOF, 3))
    for d, spec in enumerate(DOFS):
        axes[d] = spec.axis
        if spec.kind == "rotation":
            part_dofs[spec.part, counts[spec.part]] = d
            counts[spec.part] += 1
    return parents, part_dofs, axes


_PARENTS, _PART_DOFS, _DOF_AXES = _dof_tables()
#: Batches smaller than this run the single-threaded kernel. With threads that slept at once
#: (OMP_WAIT_POLICY=PASSIVE) a threaded call waited 6-12 ms for its second thread on a loaded
#: 2-core machine, so this was 4096; with the brief spin set in ``humantrack/__init__.py`` the
#: tracker's kinematics of 200 states took 0.70-0.86 ms a frame threaded against 1.25-1.29 in one
#: thread (``pipelines/benchmark.py --only tracker``, two runs each).
_PARALLEL_MIN = 128


def as_states(states: np.ndarray, name: str = "states") -> np.ndarray:
    """Validate a state batch: returns a C-contiguous float64 (N, D) array (1-D gives N = 1)."""
    arr = np.asarray(states, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != N_DOF:
        raise InputError(f"{name}: expected shape (N, {N_DOF}), got {np.shape(states)}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f"{name}: non-finite value at row {bad[0]}, entry {DOFS[bad[1]].name}")
    return np.ascontiguousarray(arr)


def forward_kinematics(states: np.ndarray, shape: BodyShape) -> PartPoses:
    """World pose of every part for a batch of states.

    Parameters
    ----------
    states : (N, D) or (D,) ndarray
        Body states (layout in :mod:`humantrack.body.layout`), mm and radians.
    shape : BodyShape
        Segment sizes and joint offsets.

    Returns
    -------
    PartPoses
        ``rotations`` (N, 15, 3, 3) and ``origins`` (N, 15, 3).

    Notes
    -----
    Each part's world rotation is its parent's times its local Euler rotation; its origin is the
    parent's origin plus the parent's rotation applied to the joint offset (Sigal et al. 2010).
    Runs a Numba kernel parallel over the batch.
    """
    x = as_states(states)
    n = x.shape[0]
    rot = np.empty((n, N_PARTS, 3, 3))
    org = np.empty((n, N_PARTS, 3))
    offsets = np.ascontiguousarray(cached_cone_table(shape).offsets)
    kernel = (
        _kinematics_kernels._forward_kinematics
        if n >= _PARALLEL_MIN
        else _kinematics_kernels._forward_kinematics_serial
    )
    kernel(x, _PARENTS, offsets, _PART_DOFS, _DOF_AXES, rot, org)
    return PartPoses(rot, org)


def part_endpoints(poses: PartPoses, shape: BodyShape) -> np.ndarray:
    """Proximal and distal end point of every part in the world.

    Parameters
    ----------
    poses : PartPoses
        From :func:`forward_kinematics`, batch of N.
    shape : BodyShape

    Returns
    -------
    (N, 15, 2, 3) ndarray
        ``[:, p, 0]`` proximal and ``[:, p, 1]`` distal end of part p, world mm.
    """
    table = shape.cone_table()
    local = np.stack([table.proximal, table.distal], axis=1)  # (15, 2, 3)
    return poses.origins[:, :, None, :] + np.einsum("npij,pej->npei", poses.rotations, local)


def _marker_weights() -> np.ndarray:
    """(15 markers, 15 parts, 2 ends) weights of end points for each marker."""
    w = np.zeros((len(MARKER_NAMES), N_PARTS, 2))
    part = {name: i for i, name in enumerate(PART_NAMES)}
    prox, dist = 0, 1

    def put(marker: str, *terms: tuple[str, int]) -> None:
        for name, end in terms:
            w[MARKER_NAMES.index(marker), part[name], end] = 1.0 / len(terms)

    put("pelvis", ("torso", dist))
    put("thorax", ("torso", prox), ("head", prox))
    put("head", ("head", dist))
    for s in ("l", "r"):
        put(f"shoulder_{s}", (f"upper_arm_{s}", prox))
        put(f"elbow_{s}", (f"upper_arm_{s}", dist), (f"lower_arm_{s}", prox))
        put(f"wrist_{s}", (f"lower_arm_{s}", dist))
        put(f"hip_{s}", (f"thigh_{s}", prox))
        put(f"knee_{s}", (f"thigh_{s}", dist), (f"shin_{s}", prox))
        put(f"ankle_{s}", (f"shin_{s}", dist))
    return w


#: ``MARKER_WEIGHTS[m, p, e]``: weight of end e (0 proximal, 1 distal) of part p in marker m.
MARKER_WEIGHTS: np.ndarray = _marker_weights()


def markers_from_endpoints(endpoints: np.ndarray) -> np.ndarray:
    """The 15 HumanEva virtual markers from segment end points.

    Parameters
    ----------
    endpoints : (N, 15, 2, 3) ndarray
        From :func:`part_endpoints`.

    Returns
    -------
    (N, 15, 3) ndarray
        Markers in :data:`~humantrack.body.layout.MARKER_NAMES` order, world mm.
    """
    return np.einsum("mpe,npei->nmi", MARKER_WEIGHTS, endpoints)


def markers(states: np.ndarray, shape: BodyShape) -> np.ndarray:
    """The 15 HumanEva virtual markers of a batch of states, (N, 15, 3) world mm."""
    return markers_from_endpoints(part_endpoints(forward_kinematics(states, shape), shape))


def lowest_points(states: np.ndarray, shape: BodyShape) -> np.ndarray:
    """Lowest z of every state's parts (cone end points minus their radii), (N,) world mm."""
    ends = part_endpoints(forward_kinematics(states, shape), shape)  # (N, P, 2, 3)
    return (ends[..., 2] - shape.radii[None]).min(axis=(1, 2))


def rest_height(shape: BodyShape) -> float:
    """How tall ``shape`` stands at rest (the zero state), mm: the head's top (its distal end)
    over the lowest point of :func:`lowest_points`."""
    rest = np.zeros((1, N_DOF))
    top = part_endpoints(forward_kinematics(rest, shape), shape)[0][..., 2].max()
    return float(top - lowest_points(rest, shape)[0])
