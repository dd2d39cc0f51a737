"""Retarget CMU motion capture onto the 15-part body: shape, per-frame state, fit residuals.

Motion capture gives joint positions of a skeleton that is not ours (CMU's 30 bones, with a
bending spine and moving clavicles). This module maps it to the 15 HumanEva virtual markers,
estimates the subject's :class:`~humantrack.body.BodyShape` (segment lengths from the mocap,
radii from the stature by :data:`~humantrack.body.shape.DEFAULT_RADIUS_RATIOS`), and fits our
state to every frame by damped least squares inside the joint limits. The fitted states are the
ground truth a tracker is graded against, and the per-marker fit residual is the floor under any
tracking error measured with it.

The same estimate and fit work on the 15 markers alone (a sequence's ``init_joints.csv``):
:func:`shape_from_markers` without toe points takes the foot from the default body and the
stature from the marker chain (:func:`stature_from_markers`), and :func:`fit_points` without end
points fits the markers only (wrist and ankle angles, which they do not show, stay at the
damping's zero).

Fit
---
For frame t the state minimises ``sum_m |marker_m(x) - target_m|^2 + w_e^2 sum_e |end_e(x) -
target_e|^2 + lambda^2 sum_j q_j^2`` subject to the joint limits, where the markers are the 15 of
:func:`~humantrack.body.markers`, the extra end points (hand and foot tips) fix wrist and ankle
angles, and the small ``lambda`` (mm per radian) picks zero for angles the points cannot see (head
twist, upper-arm twist of a straight arm). Levenberg-Marquardt with a forward-difference Jacobian
and projection onto the limits; each frame starts from the previous frame's solution.

References
----------
.. [1] K. Levenberg, "A method for the solution of certain non-linear problems in least
   squares", Quarterly of Applied Mathematics 2, 1944; D. Marquardt, SIAM J. Appl. Math. 11, 1963.
.. [2] L. Sigal, A. O. Balan and M. J. Black, "HumanEva", IJCV 87, 2010 (virtual markers).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humantrack.body.kinematics import (
    forward_kinematics,
    markers_from_endpoints,
    part_endpoints,
    rest_height,
)
from humantrack.body.layout import (
    DOFS,
    MARKER_NAMES,
    N_DOF,
    PART_NAMES,
    dof_index,
    lower_limits,
    upper_limits,
)
from humantrack.body.shape import BodyShape
from humantrack.errors import MocapError
from humantrack.io.acclaim import MocapPositions

__all__ = [
    "CMU_MARKER_JOINTS",
    "CMU_END_JOINTS",
    "RetargetResult",
    "cmu_targets",
    "estimate_shape",
    "estimate_stature",
    "shape_from_markers",
    "stature_from_markers",
    "fit_points",
    "hand_directions_to_ends",
    "fit_states",
    "retarget",
]

#: CMU joint (bone end, or "root") giving each of the 15 markers, in MARKER_NAMES order.
CMU_MARKER_JOINTS: dict[str, str] = {
    "pelvis": "root",
    "thorax": "thorax",
    "head": "head",
    "shoulder_l": "lclavicle",
    "elbow_l": "lhumerus",
    "wrist_l": "lwrist",
    "shoulder_r": "rclavicle",
    "elbow_r": "rhumerus",
    "wrist_r": "rwrist",
    "hip_l": "lhipjoint",
    "knee_l": "lfemur",
    "ankle_l": "ltibia",
    "hip_r": "rhipjoint",
    "knee_r": "rfemur",
    "ankle_r": "rtibia",
}

#: Extra CMU points matched to the distal end of a part: (part, CMU joint). CMU hands are short
#: (wrist to finger end about 67 mm), so for the hands only the direction is used: the target is
#: the point one model hand length from the wrist towards the CMU finger end.
CMU_END_JOINTS: tuple[tuple[str, str], ...] = (
    ("hand_l", "lfingers"),
    ("hand_r", "rfingers"),
    ("foot_l", "ltoes"),
    ("foot_r", "rtoes"),
)

#: Hand length as a fraction of stature (Winter, "Biomechanics and Motor Control of Human
#: Movement", segment-length table: hand 0.108 H).
HAND_LENGTH_RATIO = 0.108
#: Weight of each extra end point (CMU_END_JOINTS order) relative to the markers. The hands
#: weigh little: our one-DOF wrist cannot follow every CMU hand direction, and a strong pull
#: would drag the evaluated wrist marker off its target.
END_WEIGHTS = np.array([0.1, 0.1, 0.5, 0.5])
#: Damping of joint angles, mm of residual per radian.
ANGLE_DAMPING_MM = 5.0
#: Ankle height as a fraction of stature (Winter, same table: 0.039 H), which the 15 markers do
#: not show: :func:`stature_from_markers` adds it to the head-top-to-ankle chain. Measured on
#: the bundled CMU subject 02 clips: 1626 mm from the first frame's markers against 1600-1616
#: mm from head top over the lowest toe point (:func:`estimate_stature`).
ANKLE_HEIGHT_RATIO = 0.039


@dataclass(frozen=True)
class RetargetResult:
    """Ground truth of one clip in our body model.

    Attributes
    ----------
    shape : BodyShape
        The subject's estimated shape.
    states : (T, D) ndarray
        Fitted state per frame.
    markers : (T, 15, 3) ndarray
        Target markers from the mocap (the ground-truth joints), mm.
    fitted_markers : (T, 15, 3) ndarray
        Markers of the fitted states, mm.
    rate_hz : float
        Frame rate of ``states``.
    """

    shape: BodyShape
    states: np.ndarray
    markers: np.ndarray
    fitted_markers: np.ndarray
    rate_hz: float

    @property
    def residuals(self) -> np.ndarray:
        """Per-frame, per-marker distance of fitted to target markers, (T, 15) mm."""
        return np.linalg.norm(self.fitted_markers - self.markers, axis=-1)


def _need(mocap: MocapPositions, name: str) -> np.ndarray:
    try:
        return mocap.joint(name)
    except KeyError:
        raise MocapError(
            f"motion capture has no joint {name!r}, which retargeting needs; found "
            f"{', '.join(mocap.names)}",
            field=name,
        ) from None


def cmu_targets(mocap: MocapPositions) -> tuple[np.ndarray, np.ndarray]:
    """Target points of every frame.

    Returns
    -------
    markers : (T, 15, 3) ndarray
        The 15 virtual markers, mm, in MARKER_NAMES order.
    ends : (T, 4, 3) ndarray
        Hand and foot end points, in :data:`CMU_END_JOINTS` order.
    """
    marks = np.stack([_need(mocap, CMU_MARKER_JOINTS[m]) for m in MARKER_NAMES], axis=1)
    ends = np.stack([_need(mocap, joint) for _, joint in CMU_END_JOINTS], axis=1)
    return marks, ends


def hand_directions_to_ends(markers: np.ndarray, ends: np.ndarray, shape: BodyShape) -> np.ndarray:
    """Replace the CMU finger ends by points one model hand length from each wrist.

    Parameters
    ----------
    markers : (T, 15, 3) ndarray
    ends : (T, 4, 3) ndarray
        From :func:`cmu_targets`.
    shape : BodyShape

    Returns
    -------
    (T, 4, 3) ndarray
        A copy of ``ends`` with the two hand targets moved along the wrist-finger direction.
    """
    out = ends.copy()
    for i, side in enumerate(("l", "r")):
        wrist = markers[:, MARKER_NAMES.index(f"wrist_{side}")]
        out[:, i] = wrist + shape.hand_length * _unit(ends[:, i] - wrist)
    return out


def _dist(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.median(np.linalg.norm(a - b, axis=-1)))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def estimate_stature(mocap: MocapPositions) -> float:
    """Standing height of the subject, mm: the median head-top height over the clip's lowest toe
    point, plus 20 mm because CMU's head end sits about 2 cm below the top of the head."""
    marks, ends = cmu_targets(mocap)
    floor = float(np.min(ends[:, 2:4, 2]))
    return float(np.median(marks[:, MARKER_NAMES.index("head"), 2])) - floor + 20.0


def estimate_shape(mocap: MocapPositions) -> BodyShape:
    """Estimate the subject's body shape from motion capture.

    :func:`shape_from_markers` on the clip's 15 markers, with the stature of
    :func:`estimate_stature` and the CMU toe points for the feet.

    Parameters
    ----------
    mocap : MocapPositions
        CMU joint positions, mm, z up.

    Returns
    -------
    BodyShape
    """
    marks, ends = cmu_targets(mocap)
    return shape_from_markers(marks, estimate_stature(mocap), toes=ends[:, 2:4])


def _chain(g: dict[str, np.ndarray]) -> np.ndarray:
    """Head top over the ankles along the body at rest, per frame (T,): head, torso, the
    pelvis-to-hip-line drop, thigh and shin (legs averaged)."""
    hip_drop = np.linalg.norm(g["pelvis"] - 0.5 * (g["hip_l"] + g["hip_r"]), axis=-1)

    def length(a: str, b: str) -> np.ndarray:
        return np.linalg.norm(g[a] - g[b], axis=-1)

    return (
        length("head", "thorax")
        + length("thorax", "pelvis")
        + hip_drop
        + 0.5 * (length("knee_l", "hip_l") + length("knee_r", "hip_r"))
        + 0.5 * (length("ankle_l", "knee_l") + length("ankle_r", "knee_r"))
    )


def _by_name(markers: np.ndarray) -> dict[str, np.ndarray]:
    marks = np.asarray(markers, dtype=np.float64)
    if marks.ndim != 3 or marks.shape[1:] != (len(MARKER_NAMES), 3):
        raise ValueError(f"markers: expected shape (T, {len(MARKER_NAMES)}, 3), got {marks.shape}")
    return {name: marks[:, i] for i, name in enumerate(MARKER_NAMES)}


def stature_from_markers(markers: np.ndarray) -> float:
    """Standing height of a subject from its 15 markers, mm, whatever the pose.

    The median over frames of the chain head top - thorax - pelvis - hip line - knee - ankle
    (the lengths a body stands on at rest), divided by ``1 - ANKLE_HEIGHT_RATIO`` for the ankle's
    height over the floor.

    Parameters
    ----------
    markers : (T, 15, 3) ndarray
        In MARKER_NAMES order, mm (``head`` is the top of the head).
    """
    return float(np.median(_chain(_by_name(markers)))) / (1.0 - ANKLE_HEIGHT_RATIO)


def shape_from_markers(
    markers: np.ndarray, stature: float | None = None, toes: np.ndarray | None = None
) -> BodyShape:
    """Estimate a body shape from the 15 markers of one or more frames.

    Lengths are medians over the frames of distances between the markers (exact for rigid
    bones; a typical value where a mocap spine or neck bends). The hip offset comes from the
    rigid pelvis-hip triangle; the shoulder offset is the median of the shoulder midpoint in a
    torso frame built per frame from the pelvis-thorax axis and the shoulder line. The stature
    scales the default radii, the hand (:data:`HAND_LENGTH_RATIO`) and the pelvis cone below
    the hips.

    Parameters
    ----------
    markers : (T, 15, 3) ndarray
        In MARKER_NAMES order, mm, z up.
    stature : float, optional
        Standing height, mm; default :func:`stature_from_markers`.
    toes : (T, 2, 3) ndarray, optional
        Left and right toe points, which give the foot's length and tilt; without them the
        foot is the default body's, scaled to the stature (its rest height,
        :func:`~humantrack.body.kinematics.rest_height`).

    Returns
    -------
    BodyShape

    Raises
    ------
    ValueError
        When the markers do not have the shape (T, 15, 3), or give a zero or non-finite length.
    """
    g = _by_name(markers)
    stature = stature_from_markers(markers) if stature is None else float(stature)

    hip_mid = 0.5 * (g["hip_l"] + g["hip_r"])
    hip_half = 0.5 * _dist(g["hip_l"], g["hip_r"])
    hip_drop = _dist(g["pelvis"], hip_mid)

    z_t = _unit(g["thorax"] - g["pelvis"])
    y_t = g["shoulder_l"] - g["shoulder_r"]
    y_t = _unit(y_t - np.sum(y_t * z_t, axis=-1, keepdims=True) * z_t)
    x_t = np.cross(y_t, z_t)
    rel = 0.5 * (g["shoulder_l"] + g["shoulder_r"]) - g["thorax"]
    shoulder = np.array(
        [
            float(np.median(np.sum(rel * x_t, axis=-1))),
            0.5 * _dist(g["shoulder_l"], g["shoulder_r"]),
            float(np.median(np.sum(rel * z_t, axis=-1))),
        ]
    )

    if toes is None:
        base = BodyShape()
        foot_length = base.foot_length * stature / rest_height(base)
        foot_tilt = base.foot_tilt
    else:
        toe_l, toe_r = toes[:, 0], toes[:, 1]
        shin = _unit(np.concatenate([g["ankle_l"] - g["knee_l"], g["ankle_r"] - g["knee_r"]]))
        foot = np.concatenate([toe_l - g["ankle_l"], toe_r - g["ankle_r"]])
        foot_angle = np.arccos(np.clip(np.sum(shin * _unit(foot), axis=-1), -1.0, 1.0))
        foot_tilt = float(np.median(foot_angle)) - 0.5 * np.pi
        foot_length = float(np.median(np.linalg.norm(foot, axis=-1)))

    return BodyShape(
        torso_length=_dist(g["thorax"], g["pelvis"]),
        head_length=_dist(g["head"], g["thorax"]),
        pelvis_length=hip_drop + 0.04 * stature,
        hip_offset=np.array([0.0, hip_half, -hip_drop]),
        shoulder_offset=shoulder,
        upper_arm_length=0.5
        * (_dist(g["elbow_l"], g["shoulder_l"]) + _dist(g["elbow_r"], g["shoulder_r"])),
        lower_arm_length=0.5
        * (_dist(g["wrist_l"], g["elbow_l"]) + _dist(g["wrist_r"], g["elbow_r"])),
        hand_length=HAND_LENGTH_RATIO * stature,
        thigh_length=0.5 * (_dist(g["knee_l"], g["hip_l"]) + _dist(g["knee_r"], g["hip_r"])),
        shin_length=0.5 * (_dist(g["ankle_l"], g["knee_l"]) + _dist(g["ankle_r"], g["knee_r"])),
        foot_length=foot_length,
        foot_tilt=foot_tilt,
        radii=BodyShape.default_radii(stature),
    )


_END_PARTS = np.array([PART_NAMES.index(p) for p, _ in CMU_END_JOINTS])
_ANGLE_DOFS = np.array([i for i, d in enumerate(DOFS) if d.kind == "rotation" and i >= 6])


def _points(states: np.ndarray, shape: BodyShape) -> np.ndarray:
    """Markers and extra end points of a batch, (N, 15 + 4, 3)."""
    ends = part_endpoints(forward_kinematics(states, shape), shape)
    return np.concatenate([markers_from_endpoints(ends), ends[:, _END_PARTS, 1]], axis=1)


def _residual(points: np.ndarray, targets: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Stacked residual vectors of a batch, (N, R); ``targets`` (1, 15 or 19, 3) are the
    markers, then (when given) the end points."""
    diff = points[:, : targets.shape[1]] - targets
    if targets.shape[1] > len(MARKER_NAMES):
        diff[:, len(MARKER_NAMES) :] *= END_WEIGHTS[:, None]
    return np.concatenate(
        [diff.reshape(len(states), -1), ANGLE_DAMPING_MM * states[:, _ANGLE_DOFS]], axis=1
    )


def _initial_state(marks: np.ndarray) -> np.ndarray:
    """A standing state at the pelvis marker, facing where the hip line says."""
    x = np.zeros(N_DOF)
    x[0:3] = marks[MARKER_NAMES.index("pelvis")]
    left = marks[MARKER_NAMES.index("hip_l")] - marks[MARKER_NAMES.index("hip_r")]
    x[dof_index("root_yaw")] = np.arctan2(-left[0], left[1])
    return x


def _fit_frame(
    x0: np.ndarray,
    targets: np.ndarray,
    shape: BodyShape,
    lo: np.ndarray,
    hi: np.ndarray,
    max_iter: int,
) -> np.ndarray:
    """Levenberg-Marquardt with bound projection for one frame; returns the state (D,)."""
    steps = np.where(np.arange(N_DOF) < 3, 1e-2, 1e-5)
    x = np.clip(x0, lo, hi)
    r = _residual(_points(x[None], shape), targets[None], x[None])[0]
    cost = float(r @ r)
    mu = 1e-3
    for _ in range(max_iter):
        probe = np.repeat(x[None], N_DOF, axis=0)
        probe[np.arange(N_DOF), np.arange(N_DOF)] += steps
        rp = _residual(_points(probe, shape), targets[None], probe)
        jac = ((rp - r) / steps[:, None]).T  # (R, D)
        jtj = jac.T @ jac
        grad = jac.T @ r
        improved = False
        while mu < 1e8:
            delta = np.linalg.solve(
                jtj + mu * (np.diag(np.diag(jtj)) + 1e-6 * np.eye(N_DOF)), -grad
            )
            x_new = np.clip(x + delta, lo, hi)
            r_new = _residual(_points(x_new[None], shape), targets[None], x_new[None])[0]
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                improved = True
                gain = cost - cost_new
                x, r, cost = x_new, r_new, cost_new
                mu = max(mu / 3.0, 1e-9)
                break
            mu *= 4.0
        if not improved or gain < 1e-6 * max(cost, 1.0):
            break
    return x


def fit_points(
    markers: np.ndarray,
    ends: np.ndarray | None,
    shape: BodyShape,
    x0: np.ndarray | None = None,
    max_iter: int = 50,
) -> np.ndarray:
    """Fit our state to target points, frame after frame.

    Parameters
    ----------
    markers : (T, 15, 3) ndarray
        Target virtual markers, mm.
    ends : (T, 4, 3) ndarray or None
        Target hand and foot end points (:data:`CMU_END_JOINTS` order), mm; None fits the
        markers alone (wrist and ankle angles then stay at the damping's zero).
    shape : BodyShape
    x0 : (D,) ndarray, optional
        Start of the first frame; default a standing pose at the pelvis marker facing the way
        the hip line says.
    max_iter : int
        Levenberg-Marquardt iterations per frame (the first frame gets four times as many).

    Returns
    -------
    (T, D) ndarray
        The fitted states; frame t starts from frame t - 1's solution.
    """
    targets = np.asarray(markers, dtype=np.float64)
    if ends is not None:
        targets = np.concatenate([targets, ends], axis=1)
    lo, hi = lower_limits(), upper_limits()
    states = np.empty((len(markers), N_DOF))
    x = _initial_state(markers[0]) if x0 is None else np.asarray(x0, dtype=np.float64)
    for t in range(len(markers)):
        x = _fit_frame(x, targets[t], shape, lo, hi, max_iter * (4 if t == 0 else 1))
        states[t] = x
    return states


def fit_states(
    mocap: MocapPositions, shape: BodyShape, max_iter: int = 50
) -> tuple[np.ndarray, np.ndarray]:
    """Fit our state to every frame of a clip (see :func:`fit_points`).

    Returns
    -------
    states : (T, D) ndarray
    fitted_markers : (T, 15, 3) ndarray
    """
    marks, ends = cmu_targets(mocap)
    states = fit_points(
        marks, hand_directions_to_ends(marks, ends, shape), shape, max_iter=max_iter
    )
    fitted = _points(states, shape)[:, : len(MARKER_NAMES)]
    return states, fitted


def retarget(mocap: MocapPositions, shape: BodyShape | None = None) -> RetargetResult:
    """Estimate the shape (unless given) and fit every frame; see the module notes."""
    shape = estimate_shape(mocap) if shape is None else shape
    states, fitted = fit_states(mocap, shape)
    marks, _ = cmu_targets(mocap)
    return RetargetResult(shape, states, marks, fitted, mocap.rate_hz)
