"""Automatic start: the first frame's body state found from its silhouettes alone.

The tracker of :mod:`humantrack.tracking.tracker` continues a state it is given; HumanEva's
baseline and the paper start it at the first frame's ground truth. A capture without that
ground truth (a HumanEva trial read with :mod:`humantrack.io.humaneva`, a lab's own footage)
needs the state found from the images. :func:`auto_start` does it in three steps, all scored by
the tracker's own likelihood (the bi-directional silhouette cost of
:mod:`humantrack.likelihood.silhouette`, views fused equally as in eq. 7):

1. **Position from a visual hull** (:mod:`humantrack.tracking.hull`): the voxels inside every
   view's silhouette, cut at the floor and to their largest connected component. The hull's
   bottom is taken as the floor under the feet, its height as the stature, and the centroid of
   its pelvis slice as the pelvis position on the ground plane.
2. **Orientation and pose by search.** Every yaw of a grid (default 24 values, 15 degrees
   apart) is combined with each of a few standard poses built from the DOF layout
   (:data:`STANDARD_POSES`: standing, arms out, walking and jogging strides with either leg
   forward: the left-right mirror), each placed with its lowest point on the floor, and
   scored. Front and back are told apart with evidence (:mod:`humantrack.tracking.facing`):
   given a walking direction (:func:`hull_heading` over the next frames), only the yaws facing
   along it are searched; without one, the best candidate facing the other way is refined too
   and the lower cost decides. :attr:`AutoStart.facing` says which.
3. **Local refinement.** The best few candidates of distinct yaws are refined each by a few
   runs of the annealed particle filter (:mod:`humantrack.tracking.apf`) on the same frame,
   with a diffusion that shrinks from broad to fine; the candidate with the lowest cost wins.

Body shape
----------
The likelihood needs a body. When the caller has none (no ``groundtruth/shape.toml``),
:func:`default_shape` builds a body of Winter's proportions standing at a stature
(:func:`~humantrack.body.shape.shape_from_stature`): the subject's height when the caller knows it
(``subject.height_mm``), else the hull's height, which over-estimates the stature by up to a
voxel (and more where silhouettes bleed into shadows). A hull no person can have (outside
:data:`~humantrack.body.shape.STATURE_RANGE_MM`: silhouettes that take in a shadow, a second
person or a bad calibration) does not size the body: the given height does, or else the
default body as it is, and :attr:`AutoStart.warnings` says what was found and what was used.
The tracker's radius fit (``BodyTracker.fit_body``) can then run at the found pose.

References
----------
.. [1] A. Laurentini, "The visual hull concept for silhouette-based image understanding",
   IEEE TPAMI 16(2), 1994.
.. [2] J. Deutscher and I. Reid, "Articulated body motion capture by stochastic search",
   IJCV 61(2), 2005 (the annealed particle filter, here also used as a local optimiser).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from humantrack.body.kinematics import lowest_points, rest_height
from humantrack.body.layout import DOF_NAMES, N_DOF, dof_index
from humantrack.body.shape import STATURE_RANGE_MM, BodyShape, shape_from_stature
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.likelihood.fusion import fuse_equal
from humantrack.likelihood.silhouette import view_costs
from humantrack.render.rasterize import block_downsample, scaled_size
from humantrack.tracking.apf import AnnealedParticleFilter, APFConfig
from humantrack.tracking.body_model import BodyTrackingModel
from humantrack.tracking.facing import FacingChoice, WalkingHeading, facing_towards, walking_heading
from humantrack.tracking.hull import HullEstimate, rays_meeting_point, visual_hull
from humantrack.tracking.shape_fit import fit_radii

__all__ = [
    "STANDARD_POSES",
    "AutoStartConfig",
    "AutoStart",
    "HullEstimate",
    "auto_start",
    "default_shape",
    "hull_heading",
    "pose_state",
    "rays_meeting_point",
    "visual_hull",
]

#: Joint angles (degrees) of the standard poses the orientation search tries; unnamed DOFs 0.
STANDARD_POSES: dict[str, dict[str, float]] = {
    "standing": {
        "shoulder_l_abduction": 10, "shoulder_r_abduction": 10,
        "elbow_l_flexion": 15, "elbow_r_flexion": 15, "knee_l_flexion": 5, "knee_r_flexion": 5,
    },
    "arms_out": {
        "shoulder_l_abduction": 80, "shoulder_r_abduction": 80,
        "elbow_l_flexion": 10, "elbow_r_flexion": 10,
    },
    "walk_left_forward": {
        "hip_l_flexion": 25, "hip_r_flexion": -15, "knee_l_flexion": 10, "knee_r_flexion": 25,
        "shoulder_l_flexion": -20, "shoulder_r_flexion": 20,
        "elbow_l_flexion": 20, "elbow_r_flexion": 30,
    },
    "walk_right_forward": {
        "hip_r_flexion": 25, "hip_l_flexion": -15, "knee_r_flexion": 10, "knee_l_flexion": 25,
        "shoulder_r_flexion": -20, "shoulder_l_flexion": 20,
        "elbow_r_flexion": 20, "elbow_l_flexion": 30,
    },
    "jog_left_forward": {
        "hip_l_flexion": 35, "hip_r_flexion": -20, "knee_l_flexion": 40, "knee_r_flexion": 60,
        "shoulder_l_flexion": -30, "shoulder_r_flexion": 30,
        "elbow_l_flexion": 90, "elbow_r_flexion": 90, "waist_flexion": 10,
    },
    "jog_right_forward": {
        "hip_r_flexion": 35, "hip_l_flexion": -20, "knee_r_flexion": 40, "knee_l_flexion": 60,
        "shoulder_r_flexion": -30, "shoulder_l_flexion": 30,
        "elbow_r_flexion": 90, "elbow_l_flexion": 90, "waist_flexion": 10,
    },
}  # fmt: skip

#: Diffusion of the refinement's first run (mm, rad); later runs shrink it by ``shrink``.
_REFINE_SIGMA = {"translation": 60.0, "root_yaw": 0.15, "root_tilt": 0.06, "joint": 0.15}


@dataclass(frozen=True)
class AutoStartConfig:
    """Settings of :func:`auto_start`.

    Attributes
    ----------
    voxel_mm : float
        Edge of a visual-hull voxel.
    half_width_mm, half_height_mm : float
        Half extent of the voxel grid around the rays' meeting point, horizontally and
        vertically (2 m tall people and wide arms fit in the defaults).
    yaws : int
        Yaw values searched, evenly over the full turn.
    keep : int
        Candidates of distinct yaws (at least 45 degrees apart) that are refined.
    refine_runs : int
        Rounds of refinement per candidate; each round runs the filter once per group of
        DOFs (the root, the legs, the arms, the trunk) with the others held, then once on
        all of them.
    refine : APFConfig
        Layers and particles of each run.
    shrink : float
        Factor the diffusion is multiplied by after each round of runs.
    fit_radii : bool
        After the candidates are refined, fit the body's radii at the best one's pose
        (:func:`~humantrack.tracking.shape_fit.fit_radii`, as the tracker does at a known pose)
        and refine that candidate again with the fitted body: a body thinner than the person
        makes the likelihood prefer wrong poses. Measured on the studio jog's first frame:
        3-D error of the start 72 -> 59 mm.
    floor_z : float or None
        The floor's height (mm); the hull is cut below it (None: not cut).
    min_walk_mm : float
        Least travel of the hull's centre over the frames given to :func:`hull_heading` that
        counts as a walking direction.
    walk_yaw_deg : float
        With a walking direction, the yaws searched and refined stay within this of it (a
        person walking or running forwards faces along the walk; on the studio walk the hull's
        heading over frames 0-12 was 3-8 degrees from the true yaw). Measured on the
        benchmark rig "three_cameras" (docs/tracking.md), where frame 0's likelihood alone
        turned the start 45 degrees away.
    """

    voxel_mm: float = 40.0
    half_width_mm: float = 1200.0
    half_height_mm: float = 1400.0
    yaws: int = 24
    keep: int = 3
    refine_runs: int = 5
    refine: APFConfig = field(default_factory=lambda: APFConfig(layers=4, particles=150))
    shrink: float = 0.6
    fit_radii: bool = True
    floor_z: float | None = 0.0
    min_walk_mm: float = 150.0
    walk_yaw_deg: float = 30.0


@dataclass(frozen=True)
class AutoStart:
    """Result of :func:`auto_start`.

    Attributes
    ----------
    state : (D,) ndarray
        The starting state found.
    cost : float
        Its fused silhouette cost (eq. 7) at the search's scale.
    hull : HullEstimate
    stature : float
        Standing height of the body used, mm: the one :func:`default_shape` scaled to, or the
        given body's rest height.
    stature_source : str
        Where that height came from: ``"shape"`` (the body given), ``"height"`` (the
        ``height_mm`` given), ``"hull"`` (the hull's height) or ``"default"`` (the default
        body, the hull's height being no person's).
    candidates : (C, D) ndarray
        The refined candidates, best first.
    candidate_costs : (C,) ndarray
        Their costs.
    search_best : str
        Name of the standard pose of the winning candidate before refinement.
    shape : BodyShape
        The body the search used: the one given, or :func:`default_shape` at ``stature``
        (radii as given; the radius fit of ``config.fit_radii`` is internal to the search).
    warnings : tuple of str
        What a caller should tell: a hull outside what a person can be, and what was used.
    facing : FacingChoice
        Which way the body was found to face, and on what evidence.
    """

    state: np.ndarray
    cost: float
    hull: HullEstimate
    stature: float
    stature_source: str
    candidates: np.ndarray
    candidate_costs: np.ndarray
    search_best: str
    shape: BodyShape
    warnings: tuple[str, ...] = ()
    facing: FacingChoice | None = None


def default_shape(stature: float) -> BodyShape:
    """The body of a subject known only by ``stature`` mm: Winter's proportions
    (:func:`~humantrack.body.shape.shape_from_stature`), standing ``stature`` tall at rest."""
    return shape_from_stature(stature)


def pose_state(name: str, yaw: float = 0.0) -> np.ndarray:
    """State (D,) of a standard pose (:data:`STANDARD_POSES`) at the origin, facing ``yaw``."""
    state = np.zeros(N_DOF)
    for dof, degrees in STANDARD_POSES[name].items():
        state[dof_index(dof)] = np.deg2rad(degrees)
    state[dof_index("root_yaw")] = yaw
    return state


def _refine_sigma() -> np.ndarray:
    sigma = np.full(N_DOF, _REFINE_SIGMA["joint"])
    sigma[0:3] = _REFINE_SIGMA["translation"]
    sigma[2] *= 0.5
    sigma[3] = _REFINE_SIGMA["root_yaw"]
    sigma[4:6] = _REFINE_SIGMA["root_tilt"]
    return sigma


def _costs(states, shape, cameras, small, scale) -> np.ndarray:
    return fuse_equal(view_costs(states, shape, cameras, small, scale))


def auto_start(
    shape: BodyShape | None,
    cameras: Sequence[Camera],
    silhouettes: Sequence[np.ndarray],
    scale: int = 4,
    rng: np.random.Generator | None = None,
    config: AutoStartConfig | None = None,
    height_mm: float | None = None,
    walking: WalkingHeading | None = None,
) -> AutoStart:
    """Find the first frame's body state from its silhouettes (see the module notes).

    Parameters
    ----------
    shape : BodyShape or None
        The body; None uses :func:`default_shape` at ``height_mm``, else at the hull's height.
    cameras : sequence of K Camera
    silhouettes : sequence of K (H, W) bool ndarray
        Full-size silhouettes of one frame, in camera order.
    scale : {1, 2, 4}
        Resolution divisor of the likelihood during search and refinement.
    rng : numpy.random.Generator
        The only source of randomness (the refinement's filter); required.
    config : AutoStartConfig, optional
    height_mm : float, optional
        The subject's standing height (mm), when known; used only without ``shape``.
    walking : WalkingHeading, optional
        The hull's motion over the next frames (:func:`hull_heading`); with a heading, only
        yaws facing along it are searched.

    Returns
    -------
    AutoStart

    Raises
    ------
    InputError
        When the silhouettes cannot place a person (fewer than two views show one, or no
        voxel is inside them all), or ``rng`` is missing.
    """
    if rng is None:
        raise InputError("rng: pass a numpy.random.Generator (the refinement is random)")
    cfg = AutoStartConfig() if config is None else config
    cameras = list(cameras)
    masks = [np.asarray(m, dtype=bool) for m in silhouettes]
    if len(masks) != len(cameras):
        raise InputError(f"silhouettes: expected {len(cameras)} masks, got {len(masks)}")
    hull = _hull(cameras, masks, cfg)
    body, stature, source, warnings = _choose_body(shape, height_mm, hull.height)
    small = [_small(c, m, scale) for c, m in zip(cameras, masks, strict=True)]

    names = list(STANDARD_POSES)
    yaws = np.arange(cfg.yaws) * (2.0 * np.pi / cfg.yaws)
    states = np.stack([pose_state(n, y) for n in names for y in yaws])
    states[:, 0:2] = hull.centre[:2]
    states[:, 2] = hull.floor_z - lowest_points(states, body)
    costs = _costs(states, body, cameras, small, scale)

    heading = None if walking is None else walking.heading
    within = np.deg2rad(cfg.walk_yaw_deg)
    if heading is not None:
        costs = np.where(facing_towards(states, heading, within), costs, np.inf)
    picked = _distinct_yaws(states, costs, cfg.keep, np.deg2rad(45.0))
    picked = [i for i in picked if np.isfinite(costs[i])]
    if heading is None:
        picked = _with_other_facing(states, costs, picked)
    model = BodyTrackingModel(body, cameras, scale=scale)
    model.set_frame(small)
    apf = AnnealedParticleFilter(cfg.refine)
    refined, refined_costs = [], []
    for i in picked:
        if heading is not None:
            _keep_yaw_near(model, states[i], heading, within)
        best, best_cost = _refine(states[i], float(costs[i]), model, apf, cfg, rng)
        refined.append(best)
        refined_costs.append(best_cost)
    order = np.argsort(refined_costs, kind="stable")
    candidates = np.stack(refined)[order]
    candidate_costs = np.asarray(refined_costs)[order]
    winner = picked[int(order[0])]
    fitted = body
    if cfg.fit_radii:
        fitted = fit_radii(candidates[0], body, cameras, [small], scale=scale).shape
        model = BodyTrackingModel(fitted, cameras, scale=scale)
        model.set_frame(small)
        if heading is not None:
            _keep_yaw_near(model, candidates[0], heading, within)
        start_cost = float(-model.log_likelihood(candidates[0][None])[0])
        candidates[0], candidate_costs[0] = _refine(candidates[0], start_cost, model, apf, cfg, rng)
    facing = _facing(candidates, candidate_costs, walking)
    return AutoStart(
        state=candidates[0].copy(),
        cost=float(candidate_costs[0]),
        hull=hull,
        stature=stature,
        stature_source=source,
        candidates=candidates,
        candidate_costs=candidate_costs,
        search_best=names[winner // len(yaws)],
        shape=body,
        warnings=warnings,
        facing=facing,
    )


def _hull(cameras: Sequence[Camera], masks: Sequence[np.ndarray], cfg: AutoStartConfig):
    return visual_hull(
        cameras,
        masks,
        voxel_mm=cfg.voxel_mm,
        half_width_mm=cfg.half_width_mm,
        half_height_mm=cfg.half_height_mm,
        floor_z=cfg.floor_z,
    )


def hull_heading(
    cameras: Sequence[Camera],
    frames: Sequence[int],
    silhouettes: Sequence[Sequence[np.ndarray]],
    config: AutoStartConfig | None = None,
) -> WalkingHeading:
    """The walking direction from the visual hull's centre over a few frames.

    Parameters
    ----------
    cameras : sequence of K Camera
    frames : sequence of F int
        Frame numbers, increasing (F >= 2; for example 0, 3, ..., 12).
    silhouettes : sequence of F sequences of K (H, W) bool ndarray
        Full-size silhouettes of those frames, in camera order.
    config : AutoStartConfig, optional
        The hull's grid and ``min_walk_mm``.

    Returns
    -------
    WalkingHeading
        See :func:`humantrack.tracking.facing.walking_heading`; frames whose silhouettes place
        no one are left out.
    """
    cfg = AutoStartConfig() if config is None else config
    used, centres = [], []
    for frame, masks in zip(frames, silhouettes, strict=True):
        try:
            hull = _hull(list(cameras), [np.asarray(m, dtype=bool) for m in masks], cfg)
        except InputError:
            continue
        used.append(int(frame))
        centres.append(hull.centre[:2])
    if len(used) < 2:
        return WalkingHeading(np.asarray(used, dtype=np.int64), np.zeros((len(used), 2)), 0.0, None)
    return walking_heading(np.asarray(used), np.asarray(centres), cfg.min_walk_mm)


def _keep_yaw_near(model: BodyTrackingModel, state: np.ndarray, heading: float, within: float):
    """Bound the model's yaw to ``heading`` +- ``within``, unwrapped next to ``state``'s yaw."""
    yaw = dof_index("root_yaw")
    centre = state[yaw] + (heading - state[yaw] + np.pi) % (2.0 * np.pi) - np.pi
    model.lower = model.lower.copy()
    model.upper = model.upper.copy()
    model.lower[yaw], model.upper[yaw] = centre - within, centre + within


def _with_other_facing(states: np.ndarray, costs: np.ndarray, picked: list[int]) -> list[int]:
    """``picked`` with the best state facing more than 90 degrees from the best one added, when
    none of ``picked`` does (both facings are then refined: module notes, step 2)."""
    yaw = states[:, dof_index("root_yaw")]
    best = yaw[picked[0]]
    other = np.cos(yaw - best) < 0.0
    if other[picked].any() or not other.any():
        return picked
    j = int(np.flatnonzero(other)[np.argmin(costs[other])])
    return [*picked, j]


def _facing(
    candidates: np.ndarray, costs: np.ndarray, walking: WalkingHeading | None
) -> FacingChoice:
    """How the winner's facing was decided, with the best candidate facing the other way."""
    yaw = candidates[:, dof_index("root_yaw")]
    other = np.flatnonzero(np.cos(yaw - yaw[0]) < 0.0)
    other_yaw = float(yaw[other[0]]) if len(other) else None
    other_cost = float(costs[other[0]]) if len(other) else None
    evidence = "walking" if walking is not None and walking.heading is not None else "cost"
    return FacingChoice(evidence, float(yaw[0]), float(costs[0]), other_yaw, other_cost, walking)


def _choose_body(
    shape: BodyShape | None, height_mm: float | None, hull_height: float
) -> tuple[BodyShape, float, str, tuple[str, ...]]:
    """The search's body, its stature, where that came from, and warnings (module notes)."""
    lo, hi = STATURE_RANGE_MM
    if shape is not None:
        body, stature, source = shape, rest_height(shape), "shape"
        used = "the body given is used as it is"
    elif height_mm is not None:
        stature, source = float(height_mm), "height"
        body = default_shape(stature)
        used = f"the body is made for the given height, {stature:.0f} mm"
    elif lo <= hull_height <= hi:
        stature, source = hull_height, "hull"
        body = default_shape(stature)
    else:
        body = BodyShape()
        stature, source = rest_height(body), "default"
        used = f"the body is not scaled to it: the default body ({stature:.0f} mm tall) is used"
    if lo <= hull_height <= hi:
        return body, stature, source, ()
    warning = (
        f"the visual hull is {hull_height:.0f} mm tall, outside the {lo:.0f}-{hi:.0f} mm a "
        "person can be (silhouettes taking in a shadow or another person, or a calibration "
        f"off?); {used}"
    )
    return body, stature, source, (warning,)


def _refine(
    start: np.ndarray,
    start_cost: float,
    model: BodyTrackingModel,
    apf: AnnealedParticleFilter,
    cfg: AutoStartConfig,
    rng: np.random.Generator,
) -> tuple[np.ndarray, float]:
    """Annealed-filter runs on one frame from ``start`` (D,); the best state seen and its cost.

    Each round diffuses the groups of :data:`_REFINE_GROUPS` in turn (the others held), then
    all together, with the diffusion shrinking by ``cfg.shrink`` per round.
    """
    lower, upper = model.lower, model.upper
    best, best_cost = start.copy(), start_cost
    full = _refine_sigma()
    for r in range(cfg.refine_runs):
        for mask in _group_masks():
            sigma = full * mask * cfg.shrink**r
            result = apf.step(best[None], None, model, sigma, rng)
            trial = np.vstack([np.clip(result.estimate, lower, upper), result.particles])
            trial_costs = -model.log_likelihood(trial)
            j = int(np.argmin(trial_costs))
            if trial_costs[j] < best_cost:
                best, best_cost = trial[j].copy(), float(trial_costs[j])
    yaw = dof_index("root_yaw")
    best[yaw] = (best[yaw] + np.pi) % (2.0 * np.pi) - np.pi
    return best, best_cost


#: DOF name prefixes of the groups the refinement diffuses in turn.
_REFINE_GROUPS: tuple[tuple[str, ...], ...] = (
    ("root_",),
    ("hip_", "knee_", "ankle_"),
    ("shoulder_", "elbow_", "wrist_"),
    ("waist_", "neck_", "root_"),
)


def _group_masks() -> list[np.ndarray]:
    masks = [
        np.array([n.startswith(g) for n in DOF_NAMES], dtype=np.float64) for g in _REFINE_GROUPS
    ]
    return [*masks, np.ones(N_DOF)]


def _small(camera: Camera, mask: np.ndarray, scale: int) -> np.ndarray:
    return mask if mask.shape == scaled_size(camera, scale) else block_downsample(mask, scale)


def _distinct_yaws(states: np.ndarray, costs: np.ndarray, keep: int, gap: float) -> list[int]:
    """Indices of the ``keep`` best states whose yaws are at least ``gap`` apart."""
    yaw = states[:, dof_index("root_yaw")]
    picked: list[int] = []
    for i in np.argsort(costs, kind="stable"):
        diff = np.abs((yaw[picked] - yaw[i] + np.pi) % (2.0 * np.pi) - np.pi)
        if not picked or np.all(diff >= gap):
            picked.append(int(i))
        if len(picked) == keep:
            break
    return picked
