"""Generic annealed particle filter (paper section 2.1, eqs. 2-4; Table I without the fusion).

One call of :meth:`AnnealedParticleFilter.step` tracks one frame. It starts from the previous
frame's bottom layer, ``S_{t,M+1} = S_{t-1,1}`` (Table I), and for layers ``m = M, ..., 1``:

1. resamples N particles from layer m+1 (systematic resampling),
2. diffuses them with ``N(x, alpha^(M-m) Sigma^2)`` (eq. 2; ``Sigma`` holds per-dimension
   standard deviations, so the covariance is diagonal),
3. redraws the noise of states outside the model's limits or rejected by ``model.valid``,
4. weights them with ``p(y|x)^beta_m`` (eq. 3), ``beta_m`` found by bisection so that the
   survival rate ``(sum w)^2 / (N sum w^2)`` is about the target (0.5), as in Intel PARSEC's
   bodytrack and the HumanEva baseline.

The estimate is the weighted mean of the bottom layer (eq. 4). The filter knows nothing of
bodies: it calls a :class:`TrackingModel`. Every state dimension is treated as a plain real
number; angles are not wrapped (circular dimensions are out of scope: give such dimensions
limits or keep their diffusion small). All randomness comes from the ``numpy.random.Generator``
passed to ``step``, so one seed gives bit-identical results. Weights are kept as logs throughout.

References
----------
.. [1] J. Deutscher and I. Reid, "Articulated body motion capture by stochastic search",
   International Journal of Computer Vision, vol. 61, no. 2, pp. 185-205, 2005.
.. [2] L. Sigal, A. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", International
   Journal of Computer Vision, vol. 87, no. 1-2, pp. 4-27, 2010.
.. [3] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, "A new multi-view articulated human motion
   tracking algorithm with improved silhouette extraction and view adaptive fusion".
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from humantrack.errors import InputError
from humantrack.tracking import _apf_kernels

__all__ = [
    "APFConfig",
    "APFResult",
    "AnnealedParticleFilter",
    "LayerCallback",
    "TrackingModel",
    "find_beta",
    "survival_rate",
    "systematic_resample",
]

LayerCallback = Callable[[int, np.ndarray, np.ndarray, float], None]
"""``callback(layer, particles, log_weights, beta)``: called once per layer, m = M..1.

The arrays are read-only views: ``particles`` (N, D), normalised ``log_weights`` (N,)."""


@runtime_checkable
class TrackingModel(Protocol):
    """What the filter needs from a model of one frame.

    Attributes
    ----------
    lower, upper : (D,) ndarray
        Limits of each state dimension; ``-inf`` / ``+inf`` for none.

    Notes
    -----
    A model may also define ``valid(states: (N, D) ndarray) -> (N,) bool ndarray`` for extra
    rejection (e.g. interpenetrating limbs); the filter calls it when present.
    """

    lower: np.ndarray
    upper: np.ndarray

    def log_likelihood(self, states: np.ndarray) -> np.ndarray:
        """Return ``log p(y_t | x)`` up to a constant, (N,), for states (N, D) of this frame."""
        ...


@dataclass(frozen=True)
class APFConfig:
    """Settings of the annealed particle filter.

    Parameters
    ----------
    layers : int
        Number of annealing layers M (paper: 5).
    particles : int
        Particles per layer N (paper: 200).
    alpha : float
        Diffusion covariance shrink factor per layer: layer m uses ``alpha^(M-m) Sigma^2``.
    target_survival : float
        Survival rate ``(sum w)^2 / (N sum w^2)`` that ``beta_m`` is chosen to give.
    beta_lo, beta_hi : float
        Bisection range for ``beta_m`` (PARSEC bodytrack: [0, 1000]).
    beta_tol : float
        Bisection stops when the bracket is narrower than this (PARSEC: 1e-5).
    max_redraws : int
        Times the noise of a rejected particle is redrawn. After that it is clipped to the
        limits; if ``model.valid`` still rejects it, it gets log-weight ``-inf`` (never survives).
    """

    layers: int = 5
    particles: int = 200
    alpha: float = 0.5
    target_survival: float = 0.5
    beta_lo: float = 0.0
    beta_hi: float = 1000.0
    beta_tol: float = 1e-5
    max_redraws: int = 20

    def __post_init__(self) -> None:
        if self.layers < 1:
            raise InputError(f"expected layers >= 1, found {self.layers}", field="layers")
        if self.particles < 1:
            raise InputError(f"expected particles >= 1, found {self.particles}", field="particles")
        if not 0.0 < self.alpha <= 1.0:
            raise InputError(f"expected 0 < alpha <= 1, found {self.alpha}", field="alpha")
        if not 0.0 < self.target_survival <= 1.0:
            raise InputError(
                f"expected 0 < target_survival <= 1, found {self.target_survival}",
                field="target_survival",
            )
        if not 0.0 <= self.beta_lo < self.beta_hi < np.inf:
            raise InputError(
                f"expected 0 <= beta_lo < beta_hi < inf, found [{self.beta_lo}, {self.beta_hi}]",
                field="beta_lo",
            )
        if not self.beta_tol > 0.0:
            raise InputError(f"expected beta_tol > 0, found {self.beta_tol}", field="beta_tol")
        if self.max_redraws < 0:
            raise InputError(
                f"expected max_redraws >= 0, found {self.max_redraws}", field="max_redraws"
            )


@dataclass(frozen=True)
class APFResult:
    """Outcome of one frame.

    Attributes
    ----------
    estimate : (D,) ndarray
        Weighted mean of the bottom layer, ``x_t = sum_i pi_{t,1}^(i) x_{t,1}^(i)`` (eq. 4).
    particles : (N, D) ndarray
        Bottom-layer particles ``x_{t,1}``; pass to the next frame's ``step``.
    log_weights : (N,) ndarray
        Normalised log-weights ``log pi_{t,1}`` (logsumexp is 0); ``-inf`` for rejected states.
    log_likelihoods : (N,) ndarray
        ``log p(y_t | x_{t,1})`` of the bottom layer, as the model returned it.
    betas : (M,) ndarray
        Annealing exponents ``beta_m``, in processing order: index 0 is layer M, last is layer 1.
    survival : (M,) ndarray
        Survival rate reached at each layer, same order.
    clipped : (M,) ndarray of int
        Particles per layer still rejected after ``max_redraws`` redraws, hence clipped to the
        limits (those that ``valid`` still rejects then carry log-weight ``-inf``).
    """

    estimate: np.ndarray
    particles: np.ndarray
    log_weights: np.ndarray
    log_likelihoods: np.ndarray
    betas: np.ndarray
    survival: np.ndarray
    clipped: np.ndarray


def _logsumexp(a: np.ndarray) -> float:
    m = float(np.max(a))
    if not np.isfinite(m):
        return m
    return m + float(np.log(np.sum(np.exp(a - m))))


def _check_log_weights(log_weights: np.ndarray, name: str) -> np.ndarray:
    lw = np.asarray(log_weights, dtype=float)
    if lw.ndim != 1 or lw.size == 0:
        raise InputError(f"expected a non-empty (N,) array, found shape {lw.shape}", field=name)
    if np.any(np.isnan(lw)) or np.any(lw == np.inf):
        raise InputError("expected finite values or -inf, found NaN or +inf", field=name)
    if not np.any(np.isfinite(lw)):
        raise InputError("every entry is -inf: no particle has any weight", field=name)
    return lw


def survival_rate(log_weights: np.ndarray) -> float:
    """Survival rate ``(sum w)^2 / (N sum w^2)`` of unnormalised log-weights.

    Parameters
    ----------
    log_weights : (N,) ndarray
        Log-weights, any additive constant; ``-inf`` means weight zero.

    Returns
    -------
    float
        In ``[1/N, 1]``: 1 for equal weights, ``1/N`` when one particle holds all weight.
        ``N`` times it is the effective sample size (ESS).
    """
    lw = _check_log_weights(log_weights, "log_weights")
    rate = np.exp(2.0 * _logsumexp(lw) - _logsumexp(2.0 * lw) - np.log(lw.size))
    return float(np.clip(rate, 1.0 / lw.size, 1.0))


def find_beta(
    log_likelihoods: np.ndarray,
    target: float = 0.5,
    lo: float = 0.0,
    hi: float = 1000.0,
    tol: float = 1e-5,
) -> tuple[float, float]:
    """Annealing exponent ``beta`` whose weights ``p^beta`` give the target survival rate.

    Bisection as in Intel PARSEC's bodytrack, on weights ``w_i = exp(beta (l_i - max l))``
    (shifting by the maximum cannot overflow and leaves the survival rate unchanged); the loop
    runs in a Numba kernel (``_apf_kernels._bisect_beta``, about 27 halvings of [0, 1000]).

    Parameters
    ----------
    log_likelihoods : (N,) ndarray
        ``log p(y | x_i)`` up to a constant; ``-inf`` allowed (weight zero).
    target : float
        Wanted survival rate, in ``(0, 1]``.
    lo, hi : float
        Bisection range, ``0 <= lo < hi``.
    tol : float
        Stop when the bracket is narrower than ``tol``.

    Returns
    -------
    beta : float
        The bracket's midpoint, within ``tol / 2`` of the crossing. The survival rate does not
        increase with beta, so if even ``hi`` keeps more than ``target`` (e.g. all likelihoods
        equal) ``hi`` is returned, and if ``lo`` already keeps fewer, ``lo`` is returned.
    survival : float
        Survival rate at the returned ``beta``.
    """
    lw = _check_log_weights(log_likelihoods, "log_likelihoods")
    if not 0.0 <= lo < hi:
        raise InputError(f"expected 0 <= lo < hi, found [{lo}, {hi}]", field="lo")
    shifted = np.ascontiguousarray(lw - np.max(lw))
    beta, survival = _apf_kernels._bisect_beta(
        shifted, float(target), float(lo), float(hi), float(tol)
    )
    return float(beta), float(survival)


def systematic_resample(
    log_weights: np.ndarray, rng: np.random.Generator, n: int | None = None
) -> np.ndarray:
    """Systematic resampling: one uniform draw, ``n`` evenly spaced pointers.

    Parameters
    ----------
    log_weights : (P,) ndarray
        Log-weights, any additive constant; ``-inf`` means never drawn.
    rng : numpy.random.Generator
        Source of the single uniform offset.
    n : int, optional
        Number of draws; default ``P``.

    Returns
    -------
    (n,) ndarray of int
        Sorted parent indices. Particle i gets ``floor(n W_i)`` or ``ceil(n W_i)`` offspring.
    """
    lw = _check_log_weights(log_weights, "log_weights")
    n = lw.size if n is None else int(n)
    if n < 1:
        raise InputError(f"expected n >= 1, found {n}", field="n")
    w = np.exp(lw - _logsumexp(lw))
    cdf = np.cumsum(w)
    cdf /= cdf[-1]
    pointers = (rng.random() + np.arange(n)) / n
    idx = np.searchsorted(cdf, pointers, side="right")
    return np.minimum(idx, lw.size - 1)


class AnnealedParticleFilter:
    """Annealed particle filter over a generic :class:`TrackingModel` (paper Table I).

    Parameters
    ----------
    config : APFConfig, optional
        Layers, particles, alpha, survival target, bisection and redraw settings.

    Examples
    --------
    >>> apf = AnnealedParticleFilter(APFConfig(layers=5, particles=200))
    >>> result = apf.step(start, None, model, sigma, np.random.default_rng(0))  # doctest: +SKIP
    >>> result = apf.step(result.particles, result.log_weights, model, sigma, rng)  # +SKIP
    """

    def __init__(self, config: APFConfig | None = None) -> None:
        self.config = APFConfig() if config is None else config

    def step(
        self,
        previous_particles: np.ndarray,
        previous_log_weights: np.ndarray | None,
        model: TrackingModel,
        sigma: np.ndarray,
        rng: np.random.Generator,
        callback: LayerCallback | None = None,
    ) -> APFResult:
        """Track one frame: anneal from layer M down to layer 1.

        Parameters
        ----------
        previous_particles : (P, D) ndarray
            The previous frame's bottom layer ``S_{t-1,1}`` (Table I); P may differ from N,
            e.g. a single start pose (1, D).
        previous_log_weights : (P,) ndarray or None
            Their log-weights (any constant); None for equal weights.
        model : TrackingModel
            Log-likelihood of the current frame, limits and optional ``valid``.
        sigma : (D,) ndarray
            Diffusion standard deviation per dimension (``Sigma`` of eq. 2 is ``diag(sigma^2)``).
        rng : numpy.random.Generator
            The only source of randomness.
        callback : callable, optional
            ``callback(layer, particles, log_weights, beta)`` after each layer is weighted.

        Returns
        -------
        APFResult
            Estimate (eq. 4), bottom-layer particles and log-weights, per-layer betas and
            survival rates.
        """
        cfg = self.config
        x_prev, lw_prev, sigma, lower, upper = _check_inputs(
            previous_particles, previous_log_weights, model, sigma
        )
        valid = getattr(model, "valid", None)
        n, big_m = cfg.particles, cfg.layers
        betas = np.empty(big_m)
        survival = np.empty(big_m)
        clipped = np.zeros(big_m, dtype=np.int64)
        particles, log_weights, loglik = x_prev, lw_prev, np.zeros(0)
        for k, m in enumerate(range(big_m, 0, -1)):
            parents = particles[systematic_resample(log_weights, rng, n)]
            std = sigma * cfg.alpha ** (0.5 * (big_m - m))
            particles, ok, clipped[k] = _diffuse(
                parents, std, lower, upper, valid, rng, cfg.max_redraws
            )
            loglik = _scored(model, particles, n, f"layer {m}")
            scored = np.where(ok, loglik, -np.inf)
            beta, survival[k] = find_beta(
                scored, cfg.target_survival, cfg.beta_lo, cfg.beta_hi, cfg.beta_tol
            )
            betas[k] = beta
            shifted = scored - np.max(scored)
            with np.errstate(invalid="ignore"):
                log_weights = np.where(np.isneginf(shifted), -np.inf, beta * shifted)
            log_weights = log_weights - _logsumexp(log_weights)
            if callback is not None:
                callback(m, _readonly(particles), _readonly(log_weights), float(beta))
        estimate = np.exp(log_weights) @ particles
        return APFResult(estimate, particles, log_weights, loglik, betas, survival, clipped)


def _scored(model: TrackingModel, particles: np.ndarray, n: int, where: str) -> np.ndarray:
    """``model.log_likelihood(particles)`` as (n,) floats, checked: the wrong shape, NaN or +inf
    (said to happen at ``where``) is an :class:`~humantrack.errors.InputError`."""
    loglik = np.asarray(model.log_likelihood(particles), dtype=float)
    if loglik.shape != (n,):
        raise InputError(
            f"model.log_likelihood returned shape {loglik.shape}, expected ({n},)",
            field="log_likelihood",
        )
    if np.any(np.isnan(loglik)) or np.any(loglik == np.inf):
        raise InputError(
            f"model.log_likelihood returned NaN or +inf at {where}", field="log_likelihood"
        )
    return loglik


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


def _diffuse(
    parents: np.ndarray,
    std: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    valid: Callable[[np.ndarray], np.ndarray] | None,
    rng: np.random.Generator,
    max_redraws: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Eq. 2 diffusion with rejection.

    Returns states (N, D), which of them pass (N,) bool, and how many were still rejected after
    ``max_redraws`` and so clipped to the limits. Without ``valid`` the whole loop runs in one
    Numba kernel (``_apf_kernels._diffuse_within_limits``, the same draws in the same order, so
    the same states to the bit); with it, here in NumPy.
    """
    if valid is None:
        x = np.empty_like(parents)
        n_clipped = _apf_kernels._diffuse_within_limits(
            parents, std, lower, upper, rng, max_redraws, x
        )
        return x, np.ones(x.shape[0], dtype=bool), int(n_clipped)
    x = parents + rng.standard_normal(parents.shape) * std
    bad = _rejected(x, lower, upper, valid)
    for _ in range(max_redraws):
        if not np.any(bad):
            break
        idx = np.flatnonzero(bad)
        x[idx] = parents[idx] + rng.standard_normal((idx.size, x.shape[1])) * std
        bad[idx] = _rejected(x[idx], lower, upper, valid)
    n_clipped = int(np.count_nonzero(bad))
    if n_clipped:
        np.clip(x, lower, upper, out=x)
        bad = _rejected(x, lower, upper, valid)
    return x, ~bad, n_clipped


def _rejected(
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    valid: Callable[[np.ndarray], np.ndarray] | None,
) -> np.ndarray:
    bad = np.any((x < lower) | (x > upper), axis=1)
    if valid is not None:
        ok = np.asarray(valid(x), dtype=bool)
        if ok.shape != (x.shape[0],):
            raise InputError(
                f"model.valid returned shape {ok.shape}, expected ({x.shape[0]},)", field="valid"
            )
        bad |= ~ok
    return bad


def _check_inputs(
    previous_particles: np.ndarray,
    previous_log_weights: np.ndarray | None,
    model: TrackingModel,
    sigma: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    x = np.asarray(previous_particles, dtype=float)
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise InputError(
            f"expected a (P, D) array with P, D >= 1, found shape {x.shape}",
            field="previous_particles",
        )
    if not np.all(np.isfinite(x)):
        raise InputError("expected finite states, found NaN or inf", field="previous_particles")
    p, d = x.shape
    if previous_log_weights is None:
        lw = np.zeros(p)
    else:
        lw = _check_log_weights(previous_log_weights, "previous_log_weights")
        if lw.shape != (p,):
            raise InputError(
                f"expected shape ({p},) to match previous_particles {x.shape}, found {lw.shape}",
                field="previous_log_weights",
            )
    s = np.asarray(sigma, dtype=float)
    if s.shape != (d,):
        raise InputError(
            f"expected shape ({d},) (one per state dim), found {s.shape}",
            field="sigma",
        )
    if not np.all(np.isfinite(s) & (s >= 0)):
        raise InputError("expected finite standard deviations >= 0", field="sigma")
    lower = np.asarray(model.lower, dtype=float)
    upper = np.asarray(model.upper, dtype=float)
    for name, lim in (("lower", lower), ("upper", upper)):
        if lim.shape != (d,):
            raise InputError(f"model.{name} has shape {lim.shape}, expected ({d},)", field=name)
    if np.any(np.isnan(lower) | np.isnan(upper)) or np.any(lower > upper):
        raise InputError("expected lower <= upper in every dimension, no NaN", field="lower")
    return x, lw, s, lower, upper
