"""Numba kernels of the annealed particle filter (private; the checked wrappers are
:func:`humantrack.tracking.apf.find_beta` for the annealing exponent's bisection and
``apf._diffuse`` for the diffusion within the limits)."""

from __future__ import annotations

import numpy as np

from humantrack._jit import kernel


@kernel(inline="always")
def _survival(shifted: np.ndarray, beta: float) -> float:
    """Survival rate ``(sum w)^2 / (N sum w^2)`` of ``w_i = exp(beta * shifted_i)``, clipped to
    ``[1/N, 1]``; shifted (N,) <= 0 with -inf for weight zero (also at beta = 0)."""
    n = shifted.shape[0]
    s1 = 0.0
    s2 = 0.0
    for i in range(n):
        x = shifted[i]
        if x == -np.inf:
            continue
        w = np.exp(beta * x)
        s1 += w
        s2 += w * w
    rate = s1 * s1 / (n * s2)
    return min(max(rate, 1.0 / n), 1.0)


@kernel
def _bisect_beta(
    shifted: np.ndarray, target: float, lo: float, hi: float, tol: float
) -> tuple[float, float]:
    """Bisection of :func:`humantrack.tracking.apf.find_beta` on checked inputs: shifted (N,)
    log-likelihoods minus their maximum (so the largest is 0 and no weight overflows)."""
    s_lo = _survival(shifted, lo)
    if s_lo <= target:
        return lo, s_lo
    s_hi = _survival(shifted, hi)
    if s_hi >= target:
        return hi, s_hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if _survival(shifted, mid) > target:
            lo = mid
        else:
            hi = mid
    beta = 0.5 * (lo + hi)
    return beta, _survival(shifted, beta)


@kernel(inline="always")
def _outside(x: np.ndarray, i: int, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Whether state i of x (N, D) leaves the limits in some dimension (NaN does not)."""
    for j in range(x.shape[1]):
        if x[i, j] < lower[j] or x[i, j] > upper[j]:
            return True
    return False


@kernel
def _diffuse_within_limits(
    parents: np.ndarray,
    std: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    rng: np.random.Generator,
    max_redraws: int,
    x: np.ndarray,
) -> int:
    """Eq. 2 diffusion with the limits' rejection, for a model without ``valid``: the draws of
    :func:`humantrack.tracking.apf._diffuse` in its order, so the states are the same to the bit
    and ``rng`` ends in the same state.

    parents (N, D), std (D,), lower and upper (D,); x (N, D) receives the states. Noise for all
    states, row by row; then up to ``max_redraws`` rounds, each redrawing (in row order) every
    state still outside the limits; the states still outside after that are clipped to them.
    Returns how many were clipped.
    """
    n, d = parents.shape
    bad = np.ones(n, dtype=np.bool_)  # the first round draws for every state
    n_bad = n
    for _ in range(max_redraws + 1):
        if n_bad == 0:
            break
        for i in range(n):
            if bad[i]:
                for j in range(d):
                    x[i, j] = parents[i, j] + rng.standard_normal() * std[j]
        n_bad = 0
        for i in range(n):
            if bad[i]:
                bad[i] = _outside(x, i, lower, upper)
                n_bad += bad[i]
    if n_bad:
        for i in range(n):
            for j in range(d):
                x[i, j] = min(max(x[i, j], lower[j]), upper[j])
    return n_bad
