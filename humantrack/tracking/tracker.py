"""Track a body through a multi-view sequence: the APF with equal or view adaptive fusion.

One :class:`BodyTracker` holds the filter's particle set between frames (Table I: each frame
starts from the previous frame's bottom layer) and, for view adaptive fusion, the view weights
theta: after each frame the estimate's per-view costs give theta_{k,t} (eq. 8), which weight the
next frame's views (eq. 9). With equal fusion every frame uses eq. 7.

References
----------
.. [1] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, ISCAS 2013, sections 2.1-2.4, Table I.
.. [2] J. Deutscher and I. Reid, "Articulated body motion capture by stochastic search",
   IJCV 61(2), 2005.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from humantrack.body.layout import N_DOF
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.likelihood.edge import edge_map
from humantrack.likelihood.fusion import fuse_equal, view_weights
from humantrack.render.rasterize import scaled_size
from humantrack.tracking.apf import APFConfig, LayerCallback
from humantrack.tracking.body_model import BodyTrackingModel, default_sigma
from humantrack.tracking.motion_prior import MotionPrior
from humantrack.tracking.search import SearchConfig, make_filter
from humantrack.tracking.shape_fit import ShapeFit, fit_radii

__all__ = ["TRACKER_RING_POINTS", "TrackerConfig", "FrameEstimate", "BodyTracker"]

FUSIONS = ("equal", "adaptive")
#: Samples per cone end ring in the tracker's silhouette cost (see ``TrackerConfig``).
TRACKER_RING_POINTS = 8


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of the body tracker.

    Attributes
    ----------
    apf : APFConfig
        Layers, particles, alpha, survival target (paper: 5 layers, 200 particles).
    scale : int
        Resolution divisor of the silhouette comparison (1, 2 or 4).
    fusion : str
        ``"equal"`` (eq. 7) or ``"adaptive"`` (eqs. 8-9).
    sigma : tuple of float, optional
        Per-frame diffusion standard deviations (D,); default
        :func:`~humantrack.tracking.body_model.default_sigma`.
    velocity_gain : float
        Constant-velocity prediction: before annealing, every particle is moved by
        ``velocity_gain * (x_{t-1} - x_{t-2})``, the last change of the estimate. 0 (the paper,
        pure diffusion) turns it off. Measured on the studio jog (87 frames, 2 seeds, scale 4):
        no better than 0, because the estimate's frame-to-frame change is noisy.
    fit_shape : bool
        Before the first frame is tracked, fit the body's radii to that frame's silhouettes at
        the starting pose (:func:`~humantrack.tracking.shape_fit.fit_radii`); the lengths are
        kept. Beyond the paper, which uses a fixed body; measured in docs/results.md.
    fit_scale : int
        Resolution divisor of that fit (1, 2 or 4) when full-size silhouettes are given.
    edge_weight : float
        Weight of the optional edge term (Deutscher and Reid; HumanEva section 5.2): each
        view's cost becomes ``silhouette + edge_weight * edge``, the edge cost being the mean
        ``(1 - e)^2`` of a smoothed gradient edge map of the frame's image along the parts'
        outlines (:mod:`humantrack.likelihood.edge`), in [0, 1]. 0 (the paper's experiment)
        turns it off; > 0 needs the frames' images. At most 10.
    ring_points : int
        Samples on each end ring of a cone in the silhouette cost's model (3 to 64; default
        :data:`TRACKER_RING_POINTS` = 8, where the rasteriser's drawings use 16). A part's cost
        grows with them. Measured on the studio clips (method 3 of the paper's experiment, 5
        seeds, 1/4), 8 points were level with 16 or better on every clip (jog 63.7 against
        68.2 mm, balance 66.0 against 82.9, walk 59.3 against 58.9) and faster; see
        docs/performance.md.
    threads : bool
        Score each layer's particles on all of Numba's threads (``NUMBA_NUM_THREADS``); False
        keeps the likelihood in the calling thread (for a machine busy with other work, where
        waiting for a second thread costs more than it gives).
    lost_cost, lost_explained : float
        A frame is doubtful when its estimate's fused cost is above ``lost_cost`` or its
        explained share below ``lost_explained`` (:attr:`FrameEstimate.cost`,
        :attr:`FrameEstimate.explained_share`). Measured on the studio clips
        (docs/confidence.md): every tracked frame had cost <= 0.27 and share >= 0.67, every
        state 200 mm or more off cost >= 0.43 and share <= 0.554; the defaults lie between.
    lost_frames : int
        The track is lost after this many doubtful frames in a row (:attr:`FrameEstimate.lost`);
        a choice, not a measurement (3 frames are 50 ms at 60 Hz).
    restart_lost : bool
        When the track is lost, ``humantrack track`` restarts it from the automatic start
        (:mod:`humantrack.tracking.auto_start`) on that frame's silhouettes and tracks the
        frame again from there; the tables and the log mark the frame. The restart is kept
        only when its estimate explains the frame better (a lower mean of the per-view costs)
        than the lost track's; otherwise the track goes on as it was.
    restart_backoff : int
        After a restart that was not kept, this many more doubtful frames (on top of
        ``lost_frames``) must pass before the next attempt (:meth:`BodyTracker.hold_off`):
        where the silhouettes are poor everywhere, every pose is doubtful, and a restart
        every few frames would only cost time.
    search : SearchConfig
        Method 4's search beyond the paper (:mod:`humantrack.tracking.search`): partitioned
        annealing, a covariance that follows the particles, a learned motion prior, a local
        refinement and left-right swap moves. The default turns everything off: the paper's
        annealed particle filter.
    """

    apf: APFConfig = field(default_factory=APFConfig)
    scale: int = 4
    fusion: str = "equal"
    sigma: tuple[float, ...] | None = None
    velocity_gain: float = 0.0
    fit_shape: bool = True
    fit_scale: int = 2
    edge_weight: float = 0.0
    ring_points: int = TRACKER_RING_POINTS
    threads: bool = True
    lost_cost: float = 0.35
    lost_explained: float = 0.55
    lost_frames: int = 3
    restart_lost: bool = True
    restart_backoff: int = 10
    search: SearchConfig = field(default_factory=SearchConfig)

    def __post_init__(self) -> None:
        if self.fusion not in FUSIONS:
            raise InputError(f"expected one of {FUSIONS}, found {self.fusion!r}", field="fusion")
        if self.scale not in (1, 2, 4):
            raise InputError(f"expected 1, 2 or 4, found {self.scale!r}", field="scale")
        if self.fit_scale not in (1, 2, 4):
            raise InputError(f"expected 1, 2 or 4, found {self.fit_scale!r}", field="fit_scale")
        if not 0.0 <= self.velocity_gain <= 1.5:
            raise InputError(
                f"expected 0 <= velocity_gain <= 1.5, found {self.velocity_gain}",
                field="velocity_gain",
            )
        weight = self.edge_weight
        if isinstance(weight, bool) or not (isinstance(weight, int | float) and 0 <= weight <= 10):
            raise InputError(
                f"expected 0 <= edge_weight <= 10, found {self.edge_weight!r}", field="edge_weight"
            )
        points = self.ring_points
        if isinstance(points, bool) or not (isinstance(points, int) and 3 <= points <= 64):
            raise InputError(
                f"expected an integer 3 <= ring_points <= 64, found {points!r}",
                field="ring_points",
            )
        for name in ("threads", "restart_lost"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(
                    f"expected true or false, found {getattr(self, name)!r}", field=name
                )
        for name in ("lost_cost", "lost_explained"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, int | float) and 0 <= value <= 1):
                raise InputError(f"expected 0 <= {name} <= 1, found {value!r}", field=name)
        frames = self.lost_frames
        if isinstance(frames, bool) or not (isinstance(frames, int) and frames >= 1):
            raise InputError(
                f"expected an integer lost_frames >= 1, found {frames!r}", field="lost_frames"
            )
        wait = self.restart_backoff
        if isinstance(wait, bool) or not (isinstance(wait, int) and wait >= 0):
            raise InputError(
                f"expected an integer restart_backoff >= 0, found {wait!r}",
                field="restart_backoff",
            )
        if self.sigma is not None:
            sigma = np.asarray(self.sigma, dtype=np.float64)
            if sigma.shape != (N_DOF,) or not np.all(np.isfinite(sigma) & (sigma >= 0)):
                raise InputError(
                    f"expected {N_DOF} values (finite standard deviations >= 0), found "
                    f"shape {sigma.shape}",
                    field="sigma",
                )


@dataclass(frozen=True)
class FrameEstimate:
    """What the tracker found in one frame.

    Attributes
    ----------
    state : (D,) ndarray
        Weighted mean of the bottom layer (eq. 4).
    view_costs : (K,) ndarray
        Per-view cost of ``state``: E_{k,t} of eq. 8.
    theta : (K,) ndarray
        View weights used for this frame (equal for eq. 7).
    betas : (M,) ndarray
        Annealing exponents of the layers, layer M first.
    explained : (K,) ndarray
        Share of each view's silhouette pixels the estimate's body covers, ``|M and S| / |S|``
        (NaN where the silhouette is empty).
    lost : bool
        This frame ends ``config.lost_frames`` doubtful frames in a row (see
        :class:`TrackerConfig`).
    """

    state: np.ndarray
    view_costs: np.ndarray
    theta: np.ndarray
    betas: np.ndarray
    explained: np.ndarray
    lost: bool = False

    @property
    def cost(self) -> float:
        """The estimate's cost fused over the views with equal weights (eq. 7), whatever the
        fusion the filter used, so that runs of every method compare (docs/confidence.md)."""
        return float(fuse_equal(self.view_costs[None])[0])

    @property
    def explained_share(self) -> float:
        """:attr:`explained` fused over the views with equal weights, those with an empty
        silhouette left out; 0 when every silhouette is empty (nothing seen is explained)."""
        seen = np.isfinite(self.explained)
        return float(self.explained[seen].mean()) if seen.any() else 0.0


class BodyTracker:
    """Frame-by-frame tracker.

    Parameters
    ----------
    shape : BodyShape
        The body; with ``config.fit_shape`` its radii are refitted on the first frame.
    cameras : sequence of Camera
    config : TrackerConfig
    rng : numpy.random.Generator
        The only source of randomness.
    prior : MotionPrior, optional
        The motion prior of ``config.search.prior = "mocap"`` (needed then, unused otherwise).

    Attributes
    ----------
    shape : BodyShape
        The body in use (after the fit, once the first frame is tracked).
    base_shape : BodyShape
        The body given, before any radius fit.
    shape_fit : ShapeFit or None
        The radius fit, when it ran in this process.
    """

    def __init__(
        self,
        shape: BodyShape,
        cameras: Sequence[Camera],
        config: TrackerConfig,
        rng: np.random.Generator,
        prior: MotionPrior | None = None,
    ) -> None:
        self.config = config
        self.shape = shape
        self.base_shape = shape
        self.shape_fit: ShapeFit | None = None
        self._fit_pending = False
        self.model = self._model(shape, cameras)
        self.filter = make_filter(config.apf, config.search, prior)
        self.sigma = default_sigma() if config.sigma is None else np.asarray(config.sigma)
        self.rng = rng
        k = len(self.model.cameras)
        self.theta = np.full(k, 1.0 / k)
        self.particles: np.ndarray | None = None
        self.log_weights: np.ndarray | None = None
        self.velocity: np.ndarray | None = None
        self.last_estimate: np.ndarray | None = None
        #: True once ``last_estimate`` comes from a tracked frame, False while it is only a
        #: starting state (:meth:`initialise`, a restart) that no frame has confirmed yet.
        self.estimate_tracked = False
        self.doubtful_run = 0

    def initialise(self, state: np.ndarray) -> None:
        """Start from one known state (D,) (for example the first frame's ground truth)."""
        self._start(state)
        self._fit_pending = self.config.fit_shape

    def restart(self, state: np.ndarray) -> None:
        """Start again from ``state`` (D,) after a lost track, before the frame is tracked
        again, on the body given at construction (:attr:`base_shape`: radii fitted at a lost
        pose are not kept). No radius fit is pending: call :meth:`fit_body` to fit at
        ``state``."""
        if self.shape is not self.base_shape:
            self._set_shape(self.base_shape)
        self._start(state)
        self._fit_pending = False

    def hold_off(self) -> None:
        """After a restart that was not kept: the next frame starts a doubtful run that needs
        ``restart_backoff + lost_frames`` doubtful frames to report the track lost again
        (``doubtful_run`` counts up from ``-restart_backoff``; it is checkpointed)."""
        self.doubtful_run = -int(self.config.restart_backoff)

    def _start(self, state: np.ndarray) -> None:
        self.particles = np.asarray(state, dtype=np.float64)[None].copy()
        self.log_weights = None
        k = len(self.model.cameras)
        self.theta = np.full(k, 1.0 / k)
        self.last_estimate = self.particles[0].copy()
        self.velocity = np.zeros_like(self.last_estimate)
        self.estimate_tracked = False
        self.doubtful_run = 0

    def _model(self, shape: BodyShape, cameras: Sequence[Camera]) -> BodyTrackingModel:
        return BodyTrackingModel(
            shape,
            cameras,
            scale=self.config.scale,
            edge_weight=self.config.edge_weight,
            ring_points=self.config.ring_points,
            parallel=None if self.config.threads else False,
        )

    def _set_shape(self, shape: BodyShape) -> None:
        self.shape = shape
        self.model = self._model(shape, self.model.cameras)

    def fit_body(self, silhouettes: Sequence[np.ndarray]) -> ShapeFit:
        """Fit the radii to one silhouette per camera at the starting pose, now.

        Call after :meth:`initialise` and before the first :meth:`step` to fit on full-size
        masks of the first frame (with ``config.fit_shape`` the first step does it otherwise,
        on whatever masks it gets). Returns the fit; :attr:`shape` is updated.
        """
        if self.last_estimate is None:
            raise RuntimeError("BodyTracker: call initialise before fit_body")
        small = scaled_size(self.model.cameras[0], self.config.scale)
        scale = self.config.scale if np.shape(silhouettes[0]) == small else self.config.fit_scale
        self.shape_fit = fit_radii(
            self.last_estimate,
            self.shape,
            self.model.cameras,
            [list(silhouettes)],
            scale=scale,
            ring_points=self.config.ring_points,
        )
        self._set_shape(self.shape_fit.shape)
        self._fit_pending = False
        return self.shape_fit

    def step(
        self,
        silhouettes: Sequence[np.ndarray],
        callback: LayerCallback | None = None,
        images: Sequence[np.ndarray] | None = None,
    ) -> FrameEstimate:
        """Track one frame given one boolean silhouette per camera (full or 1/scale size).

        With ``config.fit_shape``, the first call after :meth:`initialise` first fits the radii
        to these silhouettes at the starting pose (full-size masks give a finer fit).

        ``callback(layer, particles, log_weights, beta)`` is passed to the filter and sees
        every annealing layer (for recording).

        ``images`` (one full-size (H, W, 3) uint8 RGB or (H, W) grey image per camera, in
        camera order) are needed when ``config.edge_weight > 0``: their
        :func:`~humantrack.likelihood.edge.edge_map` at ``config.scale`` feeds the edge term.
        They are not used otherwise.
        """
        if self.particles is None:
            raise RuntimeError("BodyTracker: call initialise before step")
        edge_maps = self._edge_maps(images) if self.config.edge_weight > 0.0 else None
        if self._fit_pending:
            self.fit_body(silhouettes)
        adaptive = self.config.fusion == "adaptive"
        theta = self.theta.copy()
        self.model.set_frame(silhouettes, theta if adaptive else None, edge_maps)
        start = self.particles
        if self.config.velocity_gain > 0.0 and self.velocity is not None:
            start = np.clip(
                start + self.config.velocity_gain * self.velocity,
                self.model.lower,
                self.model.upper,
            )
        result = self.filter.step(
            start, self.log_weights, self.model, self.sigma, self.rng, callback
        )
        self.particles, self.log_weights = result.particles, result.log_weights
        if self.last_estimate is not None:
            self.velocity = result.estimate - self.last_estimate
        self.last_estimate = result.estimate.copy()
        self.estimate_tracked = True
        costs = self.model.view_costs(result.estimate[None])[0]
        if adaptive:
            self.theta = view_weights(costs)
        explained = self.model.explained(result.estimate[None])[0]
        est = FrameEstimate(result.estimate, costs, theta, result.betas, explained)
        cfg = self.config
        doubtful = est.cost > cfg.lost_cost or est.explained_share < cfg.lost_explained
        self.doubtful_run = self.doubtful_run + 1 if doubtful else max(self.doubtful_run, 0)
        if self.doubtful_run >= cfg.lost_frames:
            est = replace(est, lost=True)
        return est

    def _edge_maps(self, images: Sequence[np.ndarray] | None) -> list[np.ndarray]:
        """Edge maps of one full-size image per camera at ``config.scale``."""
        cameras = self.model.cameras
        if images is None:
            raise InputError(
                f"edge_weight is {self.config.edge_weight} > 0: pass the frame's images "
                "(one per camera) to BodyTracker.step",
                field="images",
            )
        if len(images) != len(cameras):
            raise InputError(
                f"expected one image per camera ({len(cameras)}), found {len(images)}",
                field="images",
            )
        maps = []
        for camera, image in zip(cameras, images, strict=True):
            width, height = camera.size
            if np.shape(image)[:2] != (height, width):
                raise InputError(
                    f"expected a full-size image {(height, width)}, found shape {np.shape(image)}",
                    camera=camera.name,
                    field="images",
                )
            maps.append(edge_map(image, scale=self.config.scale))
        return maps

    def state_dict(self) -> dict[str, object]:
        """Everything needed to continue tracking bit-identically (for checkpoints).

        Returns arrays (``particles`` (P, D), ``log_weights`` (P,) or None, ``theta`` (K,),
        ``velocity`` (D,), ``last_estimate`` (D,), ``radii`` (15, 2) of the body in use, None
        while a shape fit is pending), ``doubtful_run`` (doubtful frames in a row, for the lost
        track) and ``rng``, the generator's ``bit_generator.state`` dict. Restore with
        :meth:`load_state_dict`.
        """
        if self.particles is None:
            raise RuntimeError("BodyTracker: nothing to save before initialise")
        return {
            "particles": self.particles.copy(),
            "log_weights": None if self.log_weights is None else self.log_weights.copy(),
            "theta": self.theta.copy(),
            "velocity": None if self.velocity is None else self.velocity.copy(),
            "last_estimate": None if self.last_estimate is None else self.last_estimate.copy(),
            "radii": None if self._fit_pending else self.shape.radii.copy(),
            "doubtful_run": self.doubtful_run,
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict[str, object]) -> None:
        """Restore what :meth:`state_dict` returned (same shape, cameras and config)."""

        def arr(key: str) -> np.ndarray | None:
            value = state[key]
            return None if value is None else np.array(value, dtype=np.float64)

        particles = arr("particles")
        if particles is None or particles.ndim != 2:
            raise InputError("state: expected 'particles' of shape (P, D)")
        self.particles = particles
        self.log_weights = arr("log_weights")
        theta = arr("theta")
        if theta is None or theta.shape != (len(self.model.cameras),):
            raise InputError(
                f"state: expected 'theta' of shape ({len(self.model.cameras)},) (one per camera)"
            )
        self.theta = theta
        self.velocity = arr("velocity")
        self.last_estimate = arr("last_estimate")
        self.estimate_tracked = self.last_estimate is not None  # saved after a tracked frame
        radii = arr("radii") if "radii" in state else None
        if radii is None:
            self._fit_pending = self.config.fit_shape
        else:
            self._set_shape(self.shape.replace(radii=radii))
            self._fit_pending = False
        self.doubtful_run = int(state.get("doubtful_run", 0))
        self.rng.bit_generator.state = state["rng"]
