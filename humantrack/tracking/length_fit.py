"""Fit the body's segment lengths to the silhouettes of several tracked frames.

A subject known only by the standing height gets a body of Winter's proportions
(:func:`~humantrack.body.shape.shape_from_stature`). A real subject's proportions differ (the
studio's CMU subject 02 has legs 6 % longer than Winter's for the height), and a body with the
wrong proportions costs the tracker more than a wrong start (docs/tracking.md, 2026-12-22). On
one frame the lengths cannot be fitted from the silhouettes: the pose found is refined to the
body, and a longer leg is as well explained by a bent knee or a lower pelvis. Over several
frames of a motion the pose changes and the lengths do not, which is what this fit uses.

Method: block coordinate descent. The unknowns are a few of Winter's stature fractions
(:data:`LENGTH_GROUPS`; the stature itself is kept), each bounded to :data:`RATIO_LIMITS` of
Winter's value (a grid point past a limit is scored at the limit). For every group a grid of
factors is tried; for each candidate body every
frame's pose is first carried over from the current body by the retargeting fit
(:func:`humantrack.io.retarget.fit_points`: the nearest pose of the new body to the current
markers), then re-annealed on that frame's silhouettes by one run of the annealed particle
filter, and the candidate's cost is the mean over the frames of the lowest fused cost (eq. 7)
found. Every candidate of a group is refined with the same random numbers (common random
numbers), so that the comparison is between bodies rather than between draws. The lowest-cost
candidate becomes the current body with its re-annealed poses; then the next group, for a few
sweeps with a grid half as wide each time.

References
----------
.. [1] D. A. Winter, "Biomechanics and Motor Control of Human Movement", 4th ed., Wiley, 2009,
   chapter 4 (segment lengths as fractions of the height).
.. [2] B. Bogin and M. I. Varela-Silva, "Leg length, body proportion, and health: a review with
   a note on beauty", International Journal of Environmental Research and Public Health 7(3),
   2010 (relative leg length varies between people and populations by several per cent).
.. [3] J. Deutscher and I. Reid, "Articulated body motion capture by stochastic search",
   IJCV 61(2), 2005 (the annealed particle filter).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from humantrack.body.kinematics import markers
from humantrack.body.shape import WINTER_STATURE_RATIOS, BodyShape, shape_from_stature
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.io.retarget import fit_points
from humantrack.tracking.apf import AnnealedParticleFilter, APFConfig
from humantrack.tracking.body_model import BodyTrackingModel, default_sigma

__all__ = ["LENGTH_GROUPS", "RATIO_LIMITS", "LengthFit", "fit_lengths"]

#: Groups of Winter's stature fractions (:data:`~humantrack.body.shape.WINTER_STATURE_RATIOS`)
#: that one factor of the fit multiplies: the legs (hip and knee heights together), the split
#: of the leg between thigh and shin (knee height), the shoulders' height (the torso's length;
#: the head, from the neck to the stature, takes up the difference), the arms (upper arm and
#: forearm) and the shoulders' width.
LENGTH_GROUPS: dict[str, tuple[str, ...]] = {
    "legs": ("hip_height", "knee_height"),
    "knees": ("knee_height",),
    "shoulders": ("shoulder_height",),
    "arms": ("upper_arm", "forearm"),
    "shoulder_width": ("shoulder_width",),
}
#: Each fitted fraction stays within these factors of Winter's: human proportions vary by a
#: few per cent (the studio's subject: legs 1.06, shoulder joints 1.05 of Winter's heights).
RATIO_LIMITS: tuple[float, float] = (0.92, 1.08)


@dataclass(frozen=True)
class LengthFit:
    """Result of :func:`fit_lengths`.

    Attributes
    ----------
    shape : BodyShape
        :func:`~humantrack.body.shape.shape_from_stature` at the stature with the fitted
        fractions, and the radii given.
    ratios : dict of str to float
        Every stature fraction of the fitted body (keys of ``WINTER_STATURE_RATIOS``).
    factors : dict of str to float
        Each fitted fraction over Winter's.
    states : (F, D) ndarray
        The frames' poses re-annealed with the fitted body.
    cost_before, cost_after : float
        Mean fused cost (eq. 7) over the frames: of the given poses and body as given (not
        re-annealed), and of ``states`` with ``shape`` (the lowest found after re-annealing,
        the given poses among the candidates). ``cost_after <= cost_before`` therefore holds
        even when no length changes; it does not measure what the lengths gained.
    candidates : int
        Bodies scored.
    """

    shape: BodyShape
    ratios: dict[str, float]
    factors: dict[str, float]
    states: np.ndarray
    cost_before: float
    cost_after: float
    candidates: int


def fit_lengths(
    states: np.ndarray,
    stature: float,
    cameras: Sequence[Camera],
    silhouettes: Sequence[Sequence[np.ndarray]],
    rng: np.random.Generator,
    radii: np.ndarray | None = None,
    scale: int = 4,
    sweeps: int = 2,
    span: float = 0.06,
    steps: int = 5,
    refine: APFConfig | None = None,
    refine_sigma: float = 1.0,
    limits: tuple[float, float] = RATIO_LIMITS,
    groups: Sequence[str] | None = None,
) -> LengthFit:
    """Fit Winter's stature fractions to the silhouettes of tracked frames (module notes).

    Parameters
    ----------
    states : (F, D) ndarray
        Poses of F >= 1 frames tracked with ``shape_from_stature(stature)`` (the more the pose
        changes between them, the better the lengths are told apart from the pose).
    stature : float
        Standing height, mm; kept.
    cameras : sequence of K Camera
    silhouettes : (F,) sequence of K bool masks each
        Those frames' silhouettes, full size or at 1/``scale``.
    rng : numpy.random.Generator
        The only source of randomness (the re-annealing).
    radii : (15, 2) ndarray, optional
        Radii of every body scored (for example those the tracker fitted); default the
        stature's default radii.
    scale : {1, 2, 4}
        Resolution divisor of the cost.
    sweeps : int
        Rounds over :data:`LENGTH_GROUPS`; each halves the grid's span.
    span : float
        First round's factors range over ``[1 - span, 1 + span]`` of the current fraction.
    steps : int
        Grid points per group and round (odd, so the current body is among them).
    refine : APFConfig, optional
        Layers and particles of each frame's re-annealing (default 3 x 60).
    refine_sigma : float
        Multiplier of the tracker's per-frame diffusion
        (:func:`~humantrack.tracking.body_model.default_sigma`) for the re-annealing.
    limits : (2,) tuple of float
        Lowest and highest factor of any fraction against Winter's (:data:`RATIO_LIMITS`).
    groups : sequence of str, optional
        Names of :data:`LENGTH_GROUPS` to fit (default all).

    Returns
    -------
    LengthFit

    Raises
    ------
    InputError
        When the numbers of states and frames differ, a group is unknown or a setting is out
        of range.
    """
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    silhouettes = [list(frame) for frame in silhouettes]
    if len(silhouettes) != len(states):
        raise InputError(
            f"silhouettes: expected one frame of masks per state ({len(states)}), "
            f"got {len(silhouettes)}"
        )
    names = list(LENGTH_GROUPS) if groups is None else list(groups)
    unknown = sorted(set(names) - set(LENGTH_GROUPS))
    if unknown:
        raise InputError(f"groups: unknown {unknown}; expected some of {list(LENGTH_GROUPS)}")
    if sweeps < 1 or steps < 3 or steps % 2 == 0 or not 0.0 < span < 1.0:
        raise InputError(
            f"expected sweeps >= 1, odd steps >= 3 and 0 < span < 1; "
            f"got sweeps={sweeps}, steps={steps}, span={span}"
        )
    if not 0.0 < limits[0] <= 1.0 <= limits[1]:
        raise InputError(f"limits: expected lo <= 1 <= hi, got {limits}")
    cameras = list(cameras)
    winter = dict(WINTER_STATURE_RATIOS)
    radii = None if radii is None else np.asarray(radii, dtype=np.float64)

    def body(ratios: dict[str, float]) -> BodyShape:
        shape = shape_from_stature(stature, ratios)
        return shape if radii is None else shape.replace(radii=radii)

    models = []
    for frame in silhouettes:
        model = BodyTrackingModel(body(winter), cameras, scale=scale)
        model.set_frame(frame)
        models.append(model)
    apf = AnnealedParticleFilter(APFConfig(layers=3, particles=60) if refine is None else refine)
    sigma = default_sigma() * float(refine_sigma)

    def frame_costs(shape: BodyShape, poses: np.ndarray) -> np.ndarray:
        out = np.empty(len(poses))
        for t, model in enumerate(models):
            model.shape = shape
            out[t] = -model.log_likelihood(poses[t][None])[0]
        return out

    def score(ratios: dict[str, float], shape_from, poses, seed) -> tuple[float, np.ndarray]:
        """Mean cost of a body with its poses carried over and re-annealed."""
        shape = body(ratios)
        local = np.random.default_rng(seed)
        marks = markers(poses, shape_from)
        best = np.empty_like(poses)
        costs = np.empty(len(poses))
        for t, model in enumerate(models):
            start = fit_points(marks[t][None], None, shape, x0=poses[t], max_iter=5)[0]
            model.shape = shape
            result = apf.step(start[None], None, model, sigma, local)
            trial = np.vstack([start, np.clip(result.estimate, model.lower, model.upper)])
            trial = np.vstack([trial, result.particles])
            trial_costs = -model.log_likelihood(trial)
            j = int(np.argmin(trial_costs))
            best[t], costs[t] = trial[j], trial_costs[j]
        return float(costs.mean()), best

    ratios = dict(winter)
    shape = body(ratios)
    poses = states.copy()
    before = float(frame_costs(shape, poses).mean())
    current = before
    scored = 0
    for sweep in range(sweeps):
        grid = 1.0 + np.linspace(-span, span, steps) * 0.5**sweep
        for name in names:
            seed = int(rng.integers(2**63))
            best, tried = None, set()
            for g in grid:
                trial = dict(ratios)
                for key in LENGTH_GROUPS[name]:
                    factor = np.clip(ratios[key] * g / winter[key], limits[0], limits[1])
                    trial[key] = float(factor * winter[key])
                key = tuple(round(trial[k], 12) for k in LENGTH_GROUPS[name])
                if key in tried:  # clipped onto a body already scored
                    continue
                tried.add(key)
                try:
                    cost, refined = score(trial, shape, poses, seed)
                except InputError:  # heights out of order: no body
                    continue
                scored += 1
                if best is None or cost < best[0]:
                    best = (cost, trial, refined)
            if best is not None:
                current, ratios, poses = best
                shape = body(ratios)
    factors = {k: ratios[k] / winter[k] for k in winter}
    return LengthFit(shape, ratios, factors, poses, before, current, scored)
