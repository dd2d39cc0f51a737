"""Numba kernel of the annealing exponent's bisection (private; the checked wrapper is
:func:`humantrack.tracking.apf.find_beta`)."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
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


@nb.njit(cache=True)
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
