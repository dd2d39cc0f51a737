"""Fit the body's segment lengths to the silhouettes of a frame whose pose is roughly known.

A subject known only by the standing height gets a body of average proportions
(:func:`humantrack.body.shape.shape_from_stature`); a person's legs, arms and shoulders are
longer or shorter than the average by tens of millimetres, and a body with the wrong ones puts
its joints, and the markers they give, that far from the person's even at the right pose. With
the stature held, the silhouettes of the first frame say more: at the pose the automatic start
found, the lengths below are chosen to minimise the tracker's own cost (the bi-directional
silhouette cost, views fused equally as in eq. 7 of Liu et al.), as
:mod:`humantrack.tracking.shape_fit` does for the radii.

Every change keeps the body's rest height: longer legs (thigh and shin in proportion) take the
same length from the torso, a longer head (the neck joint lower) takes it from the torso, and
the knee's split of the leg, the arms, the shoulders' height on the torso and their spacing
change no height. After each change the state's root is moved up or down so that its lowest
point stays where it was (the feet on the floor). Method: coordinate descent, one change at a
time over a grid of millimetres, the grid halved every sweep.

References
----------
.. [1] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, "A new multi-view articulated human motion
   tracking algorithm with improved silhouette extraction and view adaptive fusion", ISCAS 2013,
   sections 2.3 and III.
.. [2] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87(1-2),
   2010, section 5 (the body model's sizes are set per subject before tracking).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from humantrack.body.kinematics import lowest_points
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.likelihood.fusion import fuse_equal
from humantrack.likelihood.silhouette import prepare_silhouettes, view_costs

__all__ = ["LENGTH_CHANGES", "LengthFit", "apply_length_changes", "fit_lengths"]

#: The changes the fit tries, each with the largest step of its first sweep (mm).
LENGTH_CHANGES: dict[str, float] = {
    "legs": 80.0,
    "knee": 40.0,
    "arms": 60.0,
    "elbow": 30.0,
    "shoulder_height": 60.0,
    "shoulder_width": 40.0,
    "head": 40.0,
}


def _legs(s: BodyShape, d: float) -> dict:
    legs = s.thigh_length + s.shin_length
    f = (legs + d) / legs
    return {
        "thigh_length": s.thigh_length * f,
        "shin_length": s.shin_length * f,
        "torso_length": s.torso_length - d,
    }


def _arms(s: BodyShape, d: float) -> dict:
    arm = s.upper_arm_length + s.lower_arm_length
    f = (arm + d) / arm
    return {"upper_arm_length": s.upper_arm_length * f, "lower_arm_length": s.lower_arm_length * f}


def _shoulders(s: BodyShape, d: float, axis: int) -> dict:
    offset = s.shoulder_offset.copy()
    offset[axis] += d
    return {"shoulder_offset": offset}


_CHANGES: dict[str, Callable[[BodyShape, float], dict]] = {
    "legs": _legs,
    "knee": lambda s, d: {"thigh_length": s.thigh_length + d, "shin_length": s.shin_length - d},
    "arms": _arms,
    "elbow": lambda s, d: {
        "upper_arm_length": s.upper_arm_length + d,
        "lower_arm_length": s.lower_arm_length - d,
    },
    "shoulder_height": lambda s, d: _shoulders(s, d, 2),
    "shoulder_width": lambda s, d: _shoulders(s, d, 1),
    "head": lambda s, d: {"head_length": s.head_length + d, "torso_length": s.torso_length - d},
}


def apply_length_changes(shape: BodyShape, changes: dict[str, float]) -> BodyShape:
    """``shape`` with the changes of :data:`LENGTH_CHANGES` (mm each, applied in that order).

    Raises
    ------
    InputError
        For an unknown change, or one that leaves a length that is not positive.
    """
    out = shape
    for name, d in changes.items():
        if name not in _CHANGES:
            raise InputError(f"unknown length change {name!r}; expected one of {list(_CHANGES)}")
        out = out.replace(**_CHANGES[name](out, float(d)))
    return out


@dataclass(frozen=True)
class LengthFit:
    """Result of :func:`fit_lengths`.

    Attributes
    ----------
    shape : BodyShape
        The input shape with the fitted lengths (radii as given).
    state : (D,) ndarray
        The input state with its root moved so that its lowest point is where it was.
    changes : dict of str to float
        The change of every entry of :data:`LENGTH_CHANGES`, mm.
    cost_before, cost_after : float
        Fused cost (eq. 7) of the state before and after.
    """

    shape: BodyShape
    state: np.ndarray
    changes: dict[str, float]
    cost_before: float
    cost_after: float


def _placed(state: np.ndarray, shape: BodyShape, floor: float) -> np.ndarray:
    out = state.copy()
    out[2] += floor - lowest_points(out[None], shape)[0]
    return out


def fit_lengths(
    state: np.ndarray,
    shape: BodyShape,
    cameras: Sequence[Camera],
    silhouettes: Sequence[np.ndarray],
    scale: int = 4,
    sweeps: int = 3,
    steps: int = 9,
) -> LengthFit:
    """Choose the length changes of :data:`LENGTH_CHANGES` that minimise the cost at ``state``.

    Parameters
    ----------
    state : (D,) ndarray
        The body's state in this frame (for example the automatic start's).
    shape : BodyShape
        Starting shape; its rest height is kept.
    cameras : sequence of K Camera
    silhouettes : sequence of K (H, W) bool ndarray
        The frame's silhouettes, full size or at 1/``scale``.
    scale : {1, 2, 4}
        Resolution of the comparison.
    sweeps : int
        Rounds of coordinate descent; each halves the grid.
    steps : int
        Grid points per change and round (odd, so no change is among them).

    Returns
    -------
    LengthFit

    Raises
    ------
    InputError
        When a setting is out of range or the silhouettes do not match the cameras.
    """
    state = np.asarray(state, dtype=np.float64)
    if sweeps < 1 or steps < 3 or steps % 2 == 0:
        raise InputError(f"expected sweeps >= 1 and odd steps >= 3; got {sweeps}, {steps}")
    if len(silhouettes) != len(cameras):
        raise InputError(f"silhouettes: expected {len(cameras)} masks, got {len(silhouettes)}")
    masks = prepare_silhouettes(cameras, list(silhouettes), scale)
    floor = float(lowest_points(state[None], shape)[0])

    def score(changes: dict[str, float]) -> tuple[float, BodyShape, np.ndarray]:
        trial = apply_length_changes(shape, changes)
        placed = _placed(state, trial, floor)
        return (
            float(fuse_equal(view_costs(placed[None], trial, cameras, masks, scale))[0]),
            trial,
            placed,
        )

    best = {name: 0.0 for name in LENGTH_CHANGES}
    before, best_shape, best_state = score(best)
    best_cost = before
    for sweep in range(sweeps):
        for name, reach in LENGTH_CHANGES.items():
            current = dict(best)
            for d in np.linspace(-reach, reach, steps) * 0.5**sweep:
                trial = {**current, name: current[name] + float(d)}
                try:
                    c, s, x = score(trial)
                except InputError:  # a length the change made non-positive
                    continue
                if c < best_cost - 1e-12:
                    best, best_cost, best_shape, best_state = trial, c, s, x
    return LengthFit(best_shape, best_state, best, before, best_cost)
