"""The search beyond the paper, for method 4: partitioned annealing, a covariance that follows
the particles, a learned prior and a local refinement, each a switch.

The paper's filter (:mod:`humantrack.tracking.apf`) anneals all 32 state entries at once with a
fixed diagonal diffusion shrinking by ``alpha`` per layer. :class:`SearchFilter` keeps its
weighting (``p(y|x)^beta_m``, ``beta_m`` set by the survival rate, systematic resampling) and
changes what is searched, each change a switch of :class:`SearchConfig` so that every idea can
be measured alone:

* **partitions** (Deutscher and Reid's partitioned annealed particle filter; Bandouch, Engstler
  and Beetz compare it with the hierarchical form): the pelvis, torso and head are annealed
  first, then the limbs (all together, or each chain after the other), the other entries held;
* **spread**: after the first layer of a partition the diffusion is ``spread`` times the
  weighted covariance of the particle set (the APF's own scheme in Deutscher and Reid) instead of
  the fixed ``alpha^m Sigma^2``;
* **prior**: the first layer of each partition draws from the motion prior's full covariance
  (:class:`~humantrack.tracking.motion_prior.MotionPrior`) instead of the diagonal ``Sigma``;
* **refinement** and **swap moves**: :func:`~humantrack.tracking.refine.refine_state` on the
  same cost after the last layer, as Gall et al. refine after interacting simulated annealing.

With every switch off the tracker uses the paper's :class:`AnnealedParticleFilter` itself
(:func:`make_filter`), so methods 1-3 are unchanged. Method 4
(:data:`humantrack.config.METHOD4_SEARCH`) uses the prior and the refinement, the combination
the ablation of docs/results.md found best.

References
----------
.. [1] J. Deutscher and I. Reid, "Articulated body motion capture by stochastic search",
   International Journal of Computer Vision, vol. 61, no. 2, pp. 185-205, 2005.
.. [2] J. Bandouch, F. Engstler and M. Beetz, "Evaluation of hierarchical sampling strategies
   in 3D human pose estimation", BMVC 2008.
.. [3] J. Gall, B. Rosenhahn, T. Brox and H.-P. Seidel, "Optimization and filtering for human
   motion capture: a multi-layer framework", IJCV 87, 2010.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humantrack.body.layout import DOFS, N_DOF
from humantrack.errors import InputError
from humantrack.settings import setting
from humantrack.tracking.apf import (
    AnnealedParticleFilter,
    APFConfig,
    APFResult,
    LayerCallback,
    TrackingModel,
    _check_inputs,
    _logsumexp,
    _readonly,
    _scored,
    find_beta,
    systematic_resample,
)
from humantrack.tracking.motion_prior import MotionPrior
from humantrack.tracking.refine import refine_state

__all__ = ["PARTITIONS", "SearchConfig", "SearchFilter", "make_filter", "partition_index"]

#: Body parts of each partition (indices into :data:`~humantrack.body.layout.PART_NAMES`).
_GROUPS: dict[str, tuple[int, ...]] = {
    "torso": (0, 1, 2),
    "arm_l": (3, 4, 5),
    "arm_r": (6, 7, 8),
    "leg_l": (9, 10, 11),
    "leg_r": (12, 13, 14),
}
#: Values of ``SearchConfig.partitions``: the groups annealed one after the other.
PARTITIONS: dict[str, tuple[tuple[str, ...], ...]] = {
    "none": (tuple(_GROUPS),),
    "torso_limbs": (("torso",), ("arm_l", "arm_r", "leg_l", "leg_r")),
    "chains": (("torso",), ("leg_l",), ("leg_r",), ("arm_l",), ("arm_r",)),
}


def partition_index(partitions: str) -> list[np.ndarray]:
    """State entries of each partition, in annealing order.

    Parameters
    ----------
    partitions : str
        A key of :data:`PARTITIONS`.

    Returns
    -------
    list of (P_g,) int ndarray
        Sorted state indices; together they cover every entry once.
    """
    if partitions not in PARTITIONS:
        raise InputError(
            f"expected one of {tuple(PARTITIONS)}, found {partitions!r}", field="partitions"
        )
    parts = np.array([d.part for d in DOFS])
    out = []
    for groups in PARTITIONS[partitions]:
        members = [p for g in groups for p in _GROUPS[g]]
        out.append(np.flatnonzero(np.isin(parts, members)))
    return out


@dataclass(frozen=True)
class SearchConfig:
    """Method 4's search (all off: the paper's filter).

    Attributes
    ----------
    partitions : str
        ``"none"`` (all entries at once, as the paper), ``"torso_limbs"`` (pelvis, torso and
        head, then the four limbs together) or ``"chains"`` (pelvis, torso and head, then each
        leg and each arm in turn).
    torso_layers : int
        Annealing layers of the first partition (with ``partitions = "none"``, of the only
        one). 0: ``apf.layers`` without partitions, 3 with them.
    limb_layers : int
        Annealing layers of each later partition.
    spread : float
        0: layer m of a partition diffuses with ``alpha^m`` times its first layer's covariance
        (the paper). > 0: layers after the first diffuse with ``spread^2`` times the weighted
        covariance of the particle set (Deutscher and Reid's scheme).
    prior : str
        ``"sigma"``: the first layer of each partition diffuses with the diagonal Sigma;
        ``"mocap"``: with the full covariance of the motion prior the tracker is given.
    refine_iterations : int
        Rounds of the local refinement of the estimate after the last layer (0: none).
    refine_step : float
        First step of the refinement, in units of each entry's diffusion standard deviation.
    refine_expand : float
        The refinement's steps grow by this factor after a round that lowered the cost (1: they
        only shrink; :func:`~humantrack.tracking.refine.refine_state`).
    refine_expand_moved : bool
        With ``refine_expand`` > 1, grow only the steps of the entries the accepted move
        changed.
    swap_moves : bool
        The refinement also tries the estimate with the left and right legs' (and arms')
        angles exchanged.
    recentre : bool
        After a refinement, shift the bottom layer by the refinement's change (within the
        limits), so the next frame starts around the refined estimate.
    """

    partitions: str = setting("none", choices=tuple(PARTITIONS))
    torso_layers: int = setting(0, low=0, high=20)
    limb_layers: int = setting(2, low=1, high=20)
    spread: float = setting(0.0, low=0.0, high=2.0)
    prior: str = setting("sigma", choices=("sigma", "mocap"))
    refine_iterations: int = setting(0, low=0, high=100)
    refine_step: float = setting(0.5, above=0.0, high=5.0)
    refine_expand: float = setting(1.0, low=1.0, high=4.0)
    refine_expand_moved: bool = False
    swap_moves: bool = False
    recentre: bool = True

    @property
    def active(self) -> bool:
        """Whether anything differs from the paper's filter."""
        return (
            self.partitions != "none"
            or self.spread > 0.0
            or self.prior != "sigma"
            or self.refine_iterations > 0
            or self.swap_moves
        )


def make_filter(
    apf: APFConfig, search: SearchConfig, prior: MotionPrior | None = None
) -> AnnealedParticleFilter | SearchFilter:
    """The paper's filter when ``search`` changes nothing, else a :class:`SearchFilter`."""
    if not search.active:
        return AnnealedParticleFilter(apf)
    return SearchFilter(apf, search, prior)


class SearchFilter:
    """Partitioned annealing with optional particle-following spread, learned prior and refinement.

    Parameters
    ----------
    apf : APFConfig
        Particles, alpha, survival target, bisection and redraw settings (and the number of
        layers when ``search.partitions = "none"`` and ``search.torso_layers = 0``).
    search : SearchConfig
    prior : MotionPrior, optional
        Needed when ``search.prior = "mocap"``.
    """

    def __init__(
        self, apf: APFConfig, search: SearchConfig, prior: MotionPrior | None = None
    ) -> None:
        if search.prior == "mocap" and prior is None:
            raise InputError(
                "search.prior is 'mocap': give the tracker a MotionPrior learned from motion "
                "capture (humantrack.tracking.motion_prior.learn_motion_prior)",
                field="prior",
            )
        if prior is not None and prior.covariance.shape != (N_DOF, N_DOF):
            raise InputError(
                f"prior: expected a ({N_DOF}, {N_DOF}) covariance, found {prior.covariance.shape}",
                field="prior",
            )
        self.config = apf
        self.search = search
        self.prior = prior if search.prior == "mocap" else None
        self.groups = partition_index(search.partitions)
        first = search.torso_layers or (apf.layers if search.partitions == "none" else 3)
        self.layers = [first] + [search.limb_layers] * (len(self.groups) - 1)

    def step(
        self,
        previous_particles: np.ndarray,
        previous_log_weights: np.ndarray | None,
        model: TrackingModel,
        sigma: np.ndarray,
        rng: np.random.Generator,
        callback: LayerCallback | None = None,
    ) -> APFResult:
        """Track one frame; the arguments and result are those of
        :meth:`~humantrack.tracking.apf.AnnealedParticleFilter.step` (``betas``, ``survival``
        and ``clipped`` have one entry per layer of every partition, in processing order)."""
        cfg, srch = self.config, self.search
        x_prev, lw_prev, sigma, lower, upper = _check_inputs(
            previous_particles, previous_log_weights, model, sigma
        )
        valid = getattr(model, "valid", None)
        n = cfg.particles
        total = sum(self.layers)
        betas, survival = np.empty(total), np.empty(total)
        clipped = np.zeros(total, dtype=np.int64)
        particles, log_weights = x_prev, lw_prev
        loglik = scored = np.zeros(0)
        k = 0
        for index, layers in zip(self.groups, self.layers, strict=True):
            first = self._first_cholesky(index, sigma)
            for layer in range(layers):
                parents = particles[systematic_resample(log_weights, rng, n)]
                if layer == 0 or srch.spread == 0.0:
                    chol = first * cfg.alpha ** (0.5 * layer)
                else:
                    chol = srch.spread * _spread_cholesky(particles, log_weights, index, first)
                particles, ok, clipped[k] = _diffuse_block(
                    parents, index, chol, lower, upper, valid, rng, cfg.max_redraws
                )
                loglik = _scored(model, particles, n, f"layer {k + 1} of the search")
                scored = np.where(ok, loglik, -np.inf)
                betas[k], survival[k] = find_beta(
                    scored, cfg.target_survival, cfg.beta_lo, cfg.beta_hi, cfg.beta_tol
                )
                shifted = scored - np.max(scored)
                with np.errstate(invalid="ignore"):
                    log_weights = np.where(np.isneginf(shifted), -np.inf, betas[k] * shifted)
                log_weights = log_weights - _logsumexp(log_weights)
                if callback is not None:
                    callback(total - k, _readonly(particles), _readonly(log_weights), betas[k])
                k += 1
        estimate = np.exp(log_weights) @ particles
        if srch.refine_iterations > 0 or srch.swap_moves:
            steps = srch.refine_step * (sigma if self.prior is None else self.prior.std)
            best = particles[int(np.argmax(scored))]
            refined = refine_state(
                model,
                np.stack([estimate, best]),
                steps,
                srch.refine_iterations,
                self.groups,
                swap_moves=srch.swap_moves,
                expand=srch.refine_expand,
                expand_moved=srch.refine_expand_moved,
            )
            if srch.recentre:
                particles = np.clip(particles + (refined - estimate), lower, upper)
            estimate = refined
        return APFResult(estimate, particles, log_weights, loglik, betas, survival, clipped)

    def _first_cholesky(self, index: np.ndarray, sigma: np.ndarray) -> np.ndarray:
        """Cholesky factor of a partition's first-layer diffusion: prior block or diag Sigma."""
        if self.prior is not None:
            return self.prior.cholesky(index)
        return np.diag(sigma[index])


def _spread_cholesky(
    particles: np.ndarray, log_weights: np.ndarray, index: np.ndarray, first: np.ndarray
) -> np.ndarray:
    """Cholesky factor of the weighted covariance of ``particles[:, index]`` (N, P), with a
    floor of (5% of the first layer's standard deviation)^2 on the diagonal, (P, P)."""
    w = np.exp(log_weights - _logsumexp(log_weights))
    x = particles[:, index]
    centred = x - w @ x
    cov = (centred * w[:, None]).T @ centred
    floor = 0.05 * np.sqrt(np.sum(first**2, axis=1))
    cov[np.diag_indices_from(cov)] += floor**2
    return np.linalg.cholesky(cov)


def _diffuse_block(
    parents: np.ndarray,
    index: np.ndarray,
    chol: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    valid,
    rng: np.random.Generator,
    max_redraws: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Diffuse the entries ``index`` of ``parents`` (N, D) by ``z @ chol.T`` (z standard normal
    (N, P)), redrawing states outside the limits or rejected by ``valid`` up to ``max_redraws``
    times, then clipping. Returns states (N, D), which pass (N,) bool, and how many were
    clipped (eq. 2 with a full covariance on one partition)."""
    x = parents.copy()

    def draw(rows: np.ndarray) -> None:
        x[np.ix_(rows, index)] = parents[np.ix_(rows, index)] + (
            rng.standard_normal((rows.size, index.size)) @ chol.T
        )

    def rejected(rows: np.ndarray) -> np.ndarray:
        sub = x[rows]
        bad = np.any((sub < lower) | (sub > upper), axis=1)
        if valid is not None:
            bad |= ~np.asarray(valid(sub), dtype=bool)
        return bad

    rows = np.arange(x.shape[0])
    draw(rows)
    bad = rejected(rows)
    for _ in range(max_redraws):
        if not np.any(bad):
            break
        idx = np.flatnonzero(bad)
        draw(idx)
        bad[idx] = rejected(idx)
    n_clipped = int(np.count_nonzero(bad))
    if n_clipped:
        np.clip(x, lower, upper, out=x)
        bad = rejected(rows)
    return x, ~bad, n_clipped
