"""Start from the first frame's joints: the body state fitted to the 15 markers of a sequence.

HumanEva's baseline and the paper start the tracker at the first frame's pose, which HumanEva
hands out as the 15 virtual markers of that frame (a sequence's ``init_joints.csv``, see
docs/sequence-format.md). :func:`joints_start` turns them into a state of our body: the
retargeting fit of :mod:`humantrack.io.retarget` (damped least squares inside the joint limits,
:func:`~humantrack.io.retarget.fit_points`, markers only), on the given body or, without one,
on the segment lengths measured between the markers
(:func:`~humantrack.io.retarget.shape_from_markers`: radii, hands and feet scaled to the
stature). The markers are checked first: finite, a standing height a person can have
(:data:`~humantrack.body.shape.STATURE_RANGE_MM`, from the chain of
:func:`~humantrack.io.retarget.stature_from_markers`, which does not depend on the pose), and
seen by at least one camera.

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87, 2010
   (the 15 virtual markers; the baseline starts from the first frame's pose).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humantrack.body.kinematics import markers as body_markers
from humantrack.body.layout import MARKER_NAMES
from humantrack.body.shape import STATURE_RANGE_MM, BodyShape
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.io.retarget import fit_points, shape_from_markers, stature_from_markers

__all__ = ["JointsStart", "joints_start", "seen_markers"]


@dataclass(frozen=True)
class JointsStart:
    """Result of :func:`joints_start`.

    Attributes
    ----------
    state : (D,) ndarray
        The fitted starting state, within the joint limits.
    shape : BodyShape
        The body it is fitted with: the one given, or one measured from the markers.
    marker_stature : float
        The markers' standing height (:func:`~humantrack.io.retarget.stature_from_markers`), mm.
    stature : float
        The stature that sized the measured body (the given height, else ``marker_stature``);
        NaN when a body was given.
    lengths_fitted : bool
        Whether the segment lengths were measured from the markers (no body given).
    residuals : (15,) ndarray
        Distance of each fitted marker to its target, mm.
    views : tuple of str
        Cameras that see the pelvis marker.
    """

    state: np.ndarray
    shape: BodyShape
    marker_stature: float
    stature: float
    lengths_fitted: bool
    residuals: np.ndarray
    views: tuple[str, ...]


def seen_markers(points: np.ndarray, cameras: Sequence[Camera]) -> np.ndarray:
    """Which of the points each camera sees (in front of it and inside its image).

    Parameters
    ----------
    points : (M, 3) ndarray
        World mm.
    cameras : sequence of K Camera

    Returns
    -------
    (K, M) bool ndarray
    """
    out = np.zeros((len(cameras), len(points)), dtype=bool)
    for k, camera in enumerate(cameras):
        uv, depth = camera.project(points, return_depth=True)
        out[k] = (depth > 0) & camera.in_image(uv)
    return out


def joints_start(
    joints: np.ndarray,
    cameras: Sequence[Camera],
    shape: BodyShape | None = None,
    height_mm: float | None = None,
    path: str | Path | None = None,
) -> JointsStart:
    """Fit the starting state (and without ``shape`` the body) to the first frame's markers.

    Parameters
    ----------
    joints : (15, 3) ndarray
        The 15 markers in MARKER_NAMES order, world mm (``init_joints.csv``).
    cameras : sequence of Camera
    shape : BodyShape, optional
        The subject's body (``groundtruth/shape.toml``); None measures it from the markers.
    height_mm : float, optional
        The subject's standing height; sizes the measured body instead of the markers' estimate
        (ignored with ``shape``).
    path : str or Path, optional
        Where the markers came from, for messages.

    Returns
    -------
    JointsStart

    Raises
    ------
    InputError
        Naming ``path`` and the value: a marker that is not finite, a standing height outside
        :data:`~humantrack.body.shape.STATURE_RANGE_MM`, or markers no camera sees.
    """
    marks = np.asarray(joints, dtype=np.float64)
    if marks.shape != (len(MARKER_NAMES), 3):
        raise InputError(
            f"expected the {len(MARKER_NAMES)} markers of one frame (x, y, z each), found an "
            f"array of shape {marks.shape}",
            path=path,
        )
    bad = np.argwhere(~np.isfinite(marks))
    if len(bad):
        m, axis = bad[0]
        raise InputError(
            f"expected finite marker coordinates, found {marks[m, axis]}",
            path=path,
            field=f"{MARKER_NAMES[m]}_{'xyz'[axis]}",
        )
    marker_stature = stature_from_markers(marks[None])
    lo, hi = STATURE_RANGE_MM
    if not lo <= marker_stature <= hi:
        raise InputError(
            f"the markers give a standing height of {marker_stature:.0f} mm (head top over "
            f"the ankles along the body, plus the ankle's height), outside the {lo:.0f}-"
            f"{hi:.0f} mm a person can be: are the joints in millimetres, and in the order "
            f"{', '.join(MARKER_NAMES[:3])}, ...?",
            path=path,
        )
    seen = seen_markers(marks, cameras)
    if not seen.any():
        pelvis = ", ".join(f"{v:.0f}" for v in marks[0])
        raise InputError(
            f"no camera sees any of the markers (pelvis at ({pelvis}) mm): they are outside "
            f"every view of the calibration ({', '.join(c.name for c in cameras)}); are they "
            "in the calibration's world frame?",
            path=path,
        )
    views = tuple(c.name for c, s in zip(cameras, seen[:, 0], strict=True) if s)
    fitted = shape is None
    stature = float("nan")
    if shape is None:
        stature = marker_stature if height_mm is None else float(height_mm)
        try:
            shape = shape_from_markers(marks[None], stature=stature)
        except ValueError as exc:
            raise InputError(f"cannot measure a body from the markers: {exc}", path=path) from None
    state = fit_points(marks[None], None, shape)[0]
    residuals = np.linalg.norm(body_markers(state[None], shape)[0] - marks, axis=-1)
    return JointsStart(state, shape, marker_stature, stature, fitted, residuals, views)
