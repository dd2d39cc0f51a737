"""The body tracking model: adapts the body, the cameras and the likelihood to the generic filter.

The annealed particle filter of :mod:`humantrack.tracking.apf` knows nothing of bodies; this
adapter (the one module of the tracking package that joins bodies, cameras and the likelihood)
gives it, for the current frame, the log-likelihood of a batch of body states (the fused
bi-directional silhouette cost of every view, negated), the joint limits, and a default
diffusion covariance.

With ``edge_weight > 0`` each view's cost is ``silhouette + edge_weight * edge`` before the
views are fused (the optional edge term of :mod:`humantrack.likelihood.edge`); with the default
0 the edge term is not computed at all and the costs are the silhouette costs, bit for bit.

Diffusion defaults
------------------
Sigma (per-frame standard deviations at 60 Hz) is either the documented defaults of
:data:`DEFAULT_SIGMA` or estimated from motion capture with :func:`sigma_from_states`
(the standard deviation of frame-to-frame changes of retargeted states, times a gain).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from humantrack.body.kinematics import forward_kinematics
from humantrack.body.layout import DOFS, N_DOF, lower_limits, upper_limits
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.likelihood.counting import multiview_counts
from humantrack.likelihood.edge import edge_costs
from humantrack.likelihood.fusion import fuse_equal, fuse_weighted
from humantrack.likelihood.silhouette import (
    PreparedSilhouette,
    prepare_silhouettes,
    view_costs,
)
from humantrack.render.rasterize import RING_POINTS

__all__ = [
    "DEFAULT_SIGMA",
    "SIGMA_DEFAULTS",
    "default_sigma",
    "sigma_from_states",
    "BodyTrackingModel",
]


#: Default per-frame (60 Hz) diffusion standard deviation of each state dimension: twice the
#: root-mean-square frame-to-frame change of the retargeted states of CMU subject 02's three
#: bundled clips (walk, jog, balance; :func:`sigma_from_states`), rounded; the horizontal
#: translation is isotropic (the travel direction is arbitrary) and DOFs the clips never move
#: get 0.01 rad. Millimetres for the translation, radians for the angles.
SIGMA_DEFAULTS: dict[str, float] = {
    "root_tx": 40.0, "root_ty": 40.0, "root_tz": 20.0,
    "root_yaw": 0.02, "root_pitch": 0.02, "root_roll": 0.03,
    "waist_flexion": 0.03, "waist_side_bend": 0.03, "waist_twist": 0.025,
    "neck_flexion": 0.025, "neck_side_bend": 0.01, "neck_twist": 0.01,
    "shoulder_flexion": 0.08, "shoulder_abduction": 0.035, "shoulder_rotation": 0.065,
    "elbow_flexion": 0.065, "wrist_flexion": 0.045,
    "hip_flexion": 0.075, "hip_abduction": 0.04, "hip_rotation": 0.04,
    "knee_flexion": 0.115, "ankle_dorsiflexion": 0.085,
}  # fmt: skip


def default_sigma() -> np.ndarray:
    """Per-frame diffusion standard deviations at 60 Hz, (D,), from :data:`SIGMA_DEFAULTS`.

    Measured with the paper's experiment (``pipelines/paper_experiment.py``): the earlier
    guess (30 mm, 0.025 rad pelvis, 0.05 rad joints) was too small for the knees and ankles of
    the jog (they change by up to 0.18 rad per frame) and lost the legs; Sigma from motion
    capture halved the error there (docs/results.md).
    """
    sigma = np.empty(N_DOF)
    for i, d in enumerate(DOFS):
        key = d.name.replace("_l_", "_").replace("_r_", "_")
        sigma[i] = SIGMA_DEFAULTS[key]
    return sigma


#: The default diffusion (see :func:`default_sigma`).
DEFAULT_SIGMA: np.ndarray = default_sigma()


def sigma_from_states(
    states: np.ndarray | Sequence[np.ndarray], gain: float = 2.0, floor: float = 0.01
) -> np.ndarray:
    """Diffusion standard deviations estimated from motion capture, (D,).

    ``gain`` times the root-mean-square frame-to-frame change of each state dimension, pooled
    over the given sequences; the two horizontal translations share the RMS of the horizontal
    step length (so the travel direction does not matter); at least ``floor`` (mm or rad).
    The filter's diffusion has no velocity term, so the RMS (not the standard deviation
    about the mean change) is what a particle must cover each frame.

    Parameters
    ----------
    states : (T, D) ndarray or sequence of them
        State sequences at the tracker's frame rate (T >= 2 each).
    gain : float
        Multiplier (default 2: two standard deviations of the step).
    floor : float
        Smallest standard deviation returned.
    """
    seqs = [states] if isinstance(states, np.ndarray) else list(states)
    steps = []
    for x in seqs:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != N_DOF or len(x) < 2:
            raise InputError(f"states: expected (T >= 2, {N_DOF}) arrays, got {x.shape}")
        steps.append(np.diff(x, axis=0))
    d = np.concatenate(steps)
    rms = np.sqrt(np.mean(d**2, axis=0))
    rms[0] = rms[1] = np.sqrt(np.mean(d[:, 0] ** 2 + d[:, 1] ** 2))
    return np.maximum(gain * rms, floor)


class BodyTrackingModel:
    """The filter's model for one frame of a multi-view sequence.

    Parameters
    ----------
    shape : BodyShape
    cameras : sequence of Camera
    scale : {1, 2, 4}
        Resolution divisor at which silhouettes and model masks (and edge maps) are compared.
    edge_weight : float
        Weight of the edge term added to each view's silhouette cost, >= 0; 0 (default, the
        paper) leaves it out. Then :meth:`set_frame` needs edge maps.
    ring_points : int
        Samples on each end ring of the model's cones (the silhouette cost's polygons).
    parallel : bool, optional
        Score batches on all of Numba's threads (None: by batch size, see
        :func:`~humantrack.likelihood.counting.multiview_counts`).

    Attributes
    ----------
    lower, upper : (D,) ndarray
        Joint limits (states outside are redrawn by the filter).
    """

    def __init__(
        self,
        shape: BodyShape,
        cameras: Sequence[Camera],
        scale: int = 4,
        edge_weight: float = 0.0,
        ring_points: int = RING_POINTS,
        parallel: bool | None = None,
    ) -> None:
        if not (np.isfinite(edge_weight) and edge_weight >= 0.0):
            raise InputError(f"edge_weight: expected a finite number >= 0, got {edge_weight!r}")
        self.shape = shape
        self.cameras = list(cameras)
        self.scale = scale
        self.edge_weight = float(edge_weight)
        self.ring_points = int(ring_points)
        self.parallel = parallel
        self.lower = lower_limits()
        self.upper = upper_limits()
        self.silhouettes: list[PreparedSilhouette] | None = None
        self.edge_maps: list[np.ndarray] | None = None
        self.theta: np.ndarray | None = None

    def set_frame(
        self,
        silhouettes: Sequence[np.ndarray],
        theta: np.ndarray | None = None,
        edge_maps: Sequence[np.ndarray] | None = None,
    ) -> None:
        """The observation of the frame.

        Parameters
        ----------
        silhouettes : sequence of K (h, w) bool ndarray
            One silhouette per camera, at ``scale`` (or full size).
        theta : (K,) ndarray, optional
            View weights; None for equal fusion (eq. 7), else eq. 9.
        edge_maps : sequence of K (h, w) float ndarray, optional
            :func:`~humantrack.likelihood.edge.edge_map` of each view at ``scale``; needed
            when ``edge_weight > 0``, ignored otherwise.
        """
        if len(silhouettes) != len(self.cameras):
            raise InputError(
                f"silhouettes: expected one per camera ({len(self.cameras)}), "
                f"got {len(silhouettes)}"
            )
        if edge_maps is not None and len(edge_maps) != len(self.cameras):
            raise InputError(
                f"edge_maps: expected one per camera ({len(self.cameras)}), got {len(edge_maps)}"
            )
        if self.edge_weight > 0.0 and edge_maps is None:
            raise InputError(
                f"edge_maps: edge_weight is {self.edge_weight} > 0, so every frame needs one edge "
                "map per camera (humantrack.likelihood.edge_map of its image)"
            )
        # Down-sampled and prefix-summed once: every layer of the frame is scored against them.
        self.silhouettes = prepare_silhouettes(self.cameras, silhouettes, self.scale)
        self.edge_maps = None if edge_maps is None else list(edge_maps)
        self.theta = None if theta is None else np.asarray(theta, dtype=np.float64)

    def view_costs(self, states: np.ndarray) -> np.ndarray:
        """Per-view negative log-likelihoods of a batch, (N, K): the silhouette cost, plus
        ``edge_weight`` times the edge cost when ``edge_weight > 0``."""
        if self.silhouettes is None:
            raise RuntimeError("BodyTrackingModel: call set_frame before scoring states")
        costs = view_costs(
            states,
            self.shape,
            self.cameras,
            self.silhouettes,
            self.scale,
            ring_points=self.ring_points,
            parallel=self.parallel,
        )
        if self.edge_weight > 0.0:
            if self.edge_maps is None:
                raise RuntimeError("BodyTrackingModel: edge_weight > 0 but no edge maps were set")
            edges = edge_costs(states, self.shape, self.cameras, self.edge_maps, self.scale)
            costs += self.edge_weight * edges
        return costs

    def explained(self, states: np.ndarray) -> np.ndarray:
        """Share of each view's silhouette pixels the body covers, ``|M and S| / |S|``, (N, K).

        One minus the image-to-model term of the silhouette cost (before its weight); NaN in a
        view whose silhouette is empty (there is nothing to explain). Counted as the cost
        counts (same scale and ring points), for the confidence of an estimate.
        """
        if self.silhouettes is None:
            raise RuntimeError("BodyTrackingModel: call set_frame before scoring states")
        states = np.atleast_2d(np.asarray(states, dtype=np.float64))
        poses = forward_kinematics(states, self.shape)
        counts = multiview_counts(
            poses, self.shape, self.cameras, self.silhouettes, self.ring_points, self.parallel
        )
        areas = self.silhouettes.areas
        share = np.full(counts.shape[:2], np.nan)
        seen = areas > 0
        share[:, seen] = counts[:, seen, 1] / areas[seen]
        return share

    def log_likelihood(self, states: np.ndarray) -> np.ndarray:
        """Fused log-likelihood of a batch of states (N, D) -> (N,) (eq. 7 or eq. 9)."""
        costs = self.view_costs(states)
        fused = fuse_equal(costs) if self.theta is None else fuse_weighted(costs, self.theta)
        return -fused
