"""Fit the body's cone radii to the silhouettes of a frame whose pose is known.

The tracker starts from the first frame's ground-truth pose (paper section III, as in the
HumanEva baseline), but the body's radii are only stature ratios
(:mod:`humantrack.body.shape`): a model thinner or fatter than the person makes the
bi-directional likelihood of section 2.3 prefer wrong poses (a thin model slides into the
silhouette's bulk; a fat one avoids its edges). With the pose known, the radii are the only
unknowns of the first frame, so we choose them to minimise the same cost the filter uses,
summed over views (eq. 7), before tracking starts.

Method: coordinate descent over groups of parts (left and right limbs share a factor, so the
body stays symmetric), each group's radii multiplied by a factor chosen from a grid; first one
factor for the whole body, then each group, repeated for a few sweeps with a finer grid. The
depth ratios and the lengths (from motion capture) are left as they are.

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87(1-2),
   2010, section 5 (the body model's sizes are set per subject before tracking).
.. [2] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, "A new multi-view articulated human motion
   tracking algorithm with improved silhouette extraction and view adaptive fusion", ISCAS 2013,
   sections 2.3 and III.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from humantrack.body.layout import PART_NAMES
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.likelihood.fusion import fuse_equal
from humantrack.likelihood.silhouette import prepare_silhouettes, view_costs
from humantrack.render.rasterize import RING_POINTS

__all__ = ["RADIUS_GROUPS", "ShapeFit", "fit_radii"]

#: The range a fitted radius factor stays in, against the stature-ratio radii: the widths a
#: person of that stature can have. At a fixed stature a body's volume, so its mass and body-mass
#: index, grows with the square of a common radius factor: from the stature-ratio body's
#: average build, 0.75 is a body-mass index about 0.56 times as high and 1.5 one 2.25 times as
#: high, the extremes of living adults (about 12 and 50 for an average of 22). On the default
#: studio the fit ends at 0.92-1.47 (frame 0 of the walk and the balance); the widest variation
#: draws a body 1.2 times as wide. A factor past 1.5 has only been seen where the silhouettes
#: held more than the person (a real capture without plates: 2.1-3.0 unbounded; 1.5-2.0 for
#: most groups within the earlier limits of 0.5-2.0, whose fit widened the torso to 650 mm).
FACTOR_LIMITS = (0.75, 1.5)
#: Groups of parts sharing one radius factor (left and right together).
RADIUS_GROUPS: dict[str, tuple[str, ...]] = {
    "pelvis": ("pelvis",),
    "torso": ("torso",),
    "head": ("head",),
    "upper_arms": ("upper_arm_l", "upper_arm_r"),
    "lower_arms": ("lower_arm_l", "lower_arm_r"),
    "hands": ("hand_l", "hand_r"),
    "thighs": ("thigh_l", "thigh_r"),
    "shins": ("shin_l", "shin_r"),
    "feet": ("foot_l", "foot_r"),
}


@dataclass(frozen=True)
class ShapeFit:
    """Result of :func:`fit_radii`.

    Attributes
    ----------
    shape : BodyShape
        The input shape with fitted radii.
    factors : dict of str to float
        Final radius factor of every group of :data:`RADIUS_GROUPS` (relative to the input).
    cost_before, cost_after : float
        Fused cost (eq. 7) of the known pose(s) before and after, mean over frames.
    """

    shape: BodyShape
    factors: dict[str, float]
    cost_before: float
    cost_after: float


def _cost(
    states: np.ndarray,
    shape: BodyShape,
    cameras: Sequence[Camera],
    silhouettes: Sequence[Sequence[np.ndarray]],
    scale: int,
    ring_points: int,
) -> float:
    total = 0.0
    for state, frame in zip(states, silhouettes, strict=True):
        costs = view_costs(state[None], shape, cameras, frame, scale, ring_points=ring_points)
        total += float(fuse_equal(costs)[0])
    return total / len(states)


def fit_radii(
    states: np.ndarray,
    shape: BodyShape,
    cameras: Sequence[Camera],
    silhouettes: Sequence[Sequence[np.ndarray]],
    scale: int = 2,
    sweeps: int = 3,
    span: float = 0.5,
    steps: int = 11,
    ring_points: int = RING_POINTS,
    limits: tuple[float, float] = FACTOR_LIMITS,
) -> ShapeFit:
    """Choose per-group radius factors that minimise the silhouette cost of known poses.

    Parameters
    ----------
    states : (D,) or (F, D) ndarray
        Known body state(s), for example the first frame's ground truth.
    shape : BodyShape
        Starting shape (lengths kept; radii scaled).
    cameras : sequence of K Camera
    silhouettes : (F,) sequence of K bool masks each
        Observed silhouettes of those frames, full size or at 1/``scale``
        (:func:`humantrack.likelihood.silhouette.view_costs`).
    scale : {1, 2, 4}
        Resolution of the comparison (finer than the tracker's is cheap here: F poses only).
    sweeps : int
        Rounds of coordinate descent; each halves the grid's span.
    span : float
        First round's factors range over ``[1 - span, 1 + span]`` (relative to the current).
    steps : int
        Grid points per group and round (odd, so the current factor is among them).
    ring_points : int
        Samples on each end ring of the model's cones (the tracker's setting).
    limits : (2,) tuple of float
        Lowest and highest factor any part may end with (:data:`FACTOR_LIMITS`): silhouettes
        with extra foreground around the person (a poor background, a shadow) otherwise fit
        a body two or three times as wide as the person.

    Returns
    -------
    ShapeFit

    Raises
    ------
    ValueError
        When the numbers of states and silhouette frames differ or a setting is out of range.
    """
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    silhouettes = list(silhouettes)
    if len(silhouettes) != len(states):
        raise InputError(
            f"silhouettes: expected one frame of masks per state ({len(states)}), "
            f"got {len(silhouettes)}"
        )
    if sweeps < 1 or steps < 3 or steps % 2 == 0 or not 0.0 < span < 1.0:
        raise InputError(
            f"expected sweeps >= 1, odd steps >= 3 and 0 < span < 1; "
            f"got sweeps={sweeps}, steps={steps}, span={span}"
        )
    # Prepared once: the descent scores the same frames a few hundred times.
    silhouettes = [prepare_silhouettes(cameras, frame, scale) for frame in silhouettes]
    index = {name: [PART_NAMES.index(p) for p in parts] for name, parts in RADIUS_GROUPS.items()}
    base = shape.radii.copy()
    factors = np.ones(len(PART_NAMES))

    def shaped(f: np.ndarray) -> BodyShape:
        return shape.replace(radii=base * f[:, None])

    def cost(f: np.ndarray) -> float:
        return _cost(states, shaped(f), cameras, silhouettes, scale, ring_points)

    before = best = cost(factors)
    groups = [list(range(len(PART_NAMES)))] + list(index.values())
    for sweep in range(sweeps):
        grid = 1.0 + np.linspace(-span, span, steps) * 0.5**sweep
        for parts in groups:
            current = factors.copy()
            for g in grid:
                trial = current.copy()
                trial[parts] *= g
                if trial[parts].min() < limits[0] or trial[parts].max() > limits[1]:
                    continue
                c = cost(trial)
                if c < best - 1e-12:
                    best, factors = c, trial
    fitted = {name: float(factors[parts[0]]) for name, parts in index.items()}
    return ShapeFit(shaped(factors), fitted, before, best)
