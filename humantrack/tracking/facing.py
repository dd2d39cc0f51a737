"""Facing direction of the automatic start: front and back told apart with evidence.

A silhouette looks almost the same from the front and from the back, so the likelihood of one
frame (eq. 7) separates a body facing the cameras from one facing away only by small
differences (the arms' and legs' bends). :func:`~humantrack.tracking.auto_start.auto_start`
therefore decides the facing from one of two kinds of evidence:

* **The walking direction.** People walk and run forwards. :func:`walking_heading` follows the
  visual hull's centre (the pelvis-slice centroid of
  :func:`~humantrack.tracking.auto_start.visual_hull`) over the first frames and fits a straight
  line to it; when the centre moves at least ``min_walk_mm`` along that line, its direction is
  the heading, and only the yaws facing along it are searched and refined (within
  ``AutoStartConfig.walk_yaw_deg``, 30 degrees by default).
* **The likelihood.** Without that motion (a person standing, balancing or turning on the
  spot), the best candidate facing either way is refined, and the one with the lower fused cost
  is kept; :class:`FacingChoice` keeps both costs, so the log can say how far apart they were.

At yaw ``psi`` (the state's ``root_yaw``, a turn about the vertical) the body faces
``(cos psi, sin psi)`` on the floor: a hip flexion moves the knee along +x at yaw 0.

References
----------
.. [1] J. Deutscher and I. Reid, "Articulated body motion capture by stochastic search",
   IJCV 61(2), 2005 (the front-back ambiguity of silhouettes that any start must resolve).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humantrack.body.layout import dof_index
from humantrack.errors import InputError

__all__ = ["FacingChoice", "WalkingHeading", "facing_towards", "walking_heading"]


@dataclass(frozen=True)
class WalkingHeading:
    """The hull's motion over the first frames (:func:`walking_heading`).

    Attributes
    ----------
    frames : (F,) ndarray of int
        The frames whose hull centres were found.
    centres : (F, 2) ndarray
        The hull centres on the floor, mm.
    distance_mm : float
        How far the straight line fitted to the centres goes over those frames.
    heading : float or None
        Its direction (radians, anticlockwise from +x), or None when ``distance_mm`` is below
        the threshold: no walking direction to go by.
    """

    frames: np.ndarray
    centres: np.ndarray
    distance_mm: float
    heading: float | None

    def words(self) -> str:
        """What was measured, for the log."""
        span = f"frames {int(self.frames[0])}-{int(self.frames[-1])}"
        if self.heading is None:
            return f"the hull's centre moved {self.distance_mm:.0f} mm over {span}"
        return (
            f"the hull's centre moved {self.distance_mm:.0f} mm towards "
            f"{np.rad2deg(self.heading):.0f} deg over {span}"
        )


@dataclass(frozen=True)
class FacingChoice:
    """How the automatic start chose the way the body faces.

    Attributes
    ----------
    evidence : str
        ``"walking"`` (the walking direction) or ``"cost"`` (the lower fused cost of the two
        facings).
    yaw : float
        The yaw kept, radians.
    cost : float
        Its fused cost after refinement.
    other_yaw, other_cost : float or None
        The best refined candidate facing the other way (more than 90 degrees from ``yaw``),
        and its cost; None when no candidate faced that way.
    walking : WalkingHeading or None
        The motion measured, when there were later frames to measure it on.
    """

    evidence: str
    yaw: float
    cost: float
    other_yaw: float | None
    other_cost: float | None
    walking: WalkingHeading | None = None

    def words(self) -> str:
        """Which facing was chosen and why, for the log and ``start.toml``."""
        chose = f"facing {np.rad2deg(self.yaw):.0f} deg"
        if self.evidence == "walking" and self.walking is not None:
            return f"{chose}, the walking direction: {self.walking.words()}"
        other = (
            "no candidate faced the other way"
            if self.other_yaw is None
            else f"facing {np.rad2deg(self.other_yaw):.0f} deg costs {self.other_cost:.4f}"
        )
        motion = "" if self.walking is None else f"{self.walking.words()}, too little to go by; "
        return f"{chose}, the lower cost: {motion}cost {self.cost:.4f}, while {other}"


def facing_towards(states: np.ndarray, heading: float, within: float = np.pi / 2) -> np.ndarray:
    """Which states face less than ``within`` radians from ``heading``.

    Parameters
    ----------
    states : (N, D) ndarray
    heading : float
        Direction on the floor, radians anticlockwise from +x.
    within : float
        Largest angle between the body's facing ``(cos yaw, sin yaw)`` and ``heading``.

    Returns
    -------
    (N,) bool ndarray
    """
    yaw = np.asarray(states, dtype=np.float64)[:, dof_index("root_yaw")]
    return np.cos(yaw - heading) > np.cos(within)


def walking_heading(
    frames: np.ndarray, centres: np.ndarray, min_walk_mm: float = 150.0
) -> WalkingHeading:
    """The walking direction from the hull's centres over the first frames (module notes).

    A straight line is fitted to the centres against the frame number by least squares; the
    distance is that line's travel from the first frame to the last.

    Parameters
    ----------
    frames : (F,) array_like of int
        Frame numbers, increasing, F >= 2.
    centres : (F, 2) or (F, 3) array_like
        Hull centres (x, y[, z]) of those frames, mm; z is not used.
    min_walk_mm : float
        Least travel that gives a heading.

    Returns
    -------
    WalkingHeading

    Raises
    ------
    InputError
        Fewer than two frames, or centres that do not match the frames.
    """
    t = np.asarray(frames, dtype=np.float64)
    xy = np.asarray(centres, dtype=np.float64)
    if t.ndim != 1 or len(t) < 2 or xy.ndim != 2 or len(xy) != len(t) or xy.shape[1] < 2:
        raise InputError(
            f"walking heading: expected F >= 2 frames and (F, 2) centres, found frames of shape "
            f"{t.shape} and centres of shape {xy.shape}"
        )
    xy = xy[:, :2]
    dt = t - t.mean()
    slope = (dt @ (xy - xy.mean(axis=0))) / float(dt @ dt)
    travel = slope * (t[-1] - t[0])
    distance = float(np.hypot(*travel))
    heading = float(np.arctan2(travel[1], travel[0])) if distance >= min_walk_mm else None
    return WalkingHeading(t.astype(np.int64), xy, distance, heading)
