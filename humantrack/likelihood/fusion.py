"""Fusing per-view negative log-likelihoods: equal (eq. 7) and view adaptive (eqs. 8-9).

Liu et al. [2]_ (sections 2.3-2.4 and Table I) combine the costs
``c[i, k, l] = -log p^l(y_t^(k) | x_i)`` of N particles in K views under |L| likelihood
functions:

* eq. 7, equal fusion (the HumanEva baseline [1]_):
  ``-log p(y_t | x_i) = (1/K) (1/|L|) sum_k sum_l c[i, k, l]``;
* eq. 8, view weights from the frame's estimate ``x_t``:
  ``theta_{k,t} = E_{k,t} / sum_k E_{k,t}`` with ``E_{k,t} ∝ -log p(y_t^(k) | x_t)``;
* eq. 9, weighted fusion with the previous frame's weights:
  ``-log p(y_t | x_i) = (1/|L|) sum_k theta_{k,t-1} sum_l c[i, k, l]``.

Normalisation
-------------
Eq. 9 is used exactly as printed, with no extra factor: because the ``theta_k`` sum to 1, eq. 9
is a weighted mean over views and eq. 7 is its unweighted mean, so ``theta_k = 1/K`` gives eq. 7
exactly (:func:`fuse_equal` is computed as :func:`fuse_weighted` with ``theta = 1/K``, so the two
agree bit for bit). The fused cost therefore keeps the scale of one view's cost, and the
annealing exponents (chosen from the survival rate) need not change between the two rules.

A view whose estimate matches worse gets a larger weight (eq. 8), so the next frame's particles
are pushed to fit that view better. When every ``E_k`` is 0 (a perfect match everywhere) eq. 8 is
0/0 and the weights fall back to equal, ``1/K``.

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87, 2010.
.. [2] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, "A new multi-view articulated human motion
   tracking algorithm with improved silhouette extraction and view adaptive fusion",
   ISCAS 2013, eqs. 7-9 and Table I.
"""

from __future__ import annotations

import numpy as np

from humantrack.errors import InputError

__all__ = ["ViewWeights", "equal_weights", "fuse_equal", "fuse_weighted", "view_weights"]


def _check_costs(costs: np.ndarray) -> np.ndarray:
    """Costs as an (N, K, L) float64 array; (N, K) means one likelihood function."""
    c = np.asarray(costs, dtype=np.float64)
    if c.ndim == 2:
        c = c[:, :, None]
    if c.ndim != 3 or c.shape[1] == 0 or c.shape[2] == 0:
        raise InputError(
            f"expected shape (N, K) or (N, K, L) with K, L >= 1, got {np.shape(costs)}",
            field="costs",
        )
    return c


def equal_weights(n_views: int) -> np.ndarray:
    """The equal view weights ``theta_k = 1/K``, shape (K,)."""
    if n_views < 1:
        raise InputError(f"expected at least 1 view, got {n_views}", field="n_views")
    return np.full(n_views, 1.0 / n_views)


def fuse_weighted(costs: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """View adaptive fusion, paper eq. 9.

    Parameters
    ----------
    costs : (N, K) or (N, K, L) ndarray
        ``-log p^l(y_t^(k) | x_i)`` per particle, view (and likelihood function).
    theta : (K,) ndarray
        View weights ``theta_{k,t-1}`` (:func:`view_weights`), non-negative, summing to 1.

    Returns
    -------
    (N,) float64 ndarray
        ``(1/|L|) sum_k theta_k sum_l costs[i, k, l]``.

    Raises
    ------
    InputError
        When ``theta`` does not have one finite non-negative entry per view summing to 1.
    """
    c = _check_costs(costs)
    t = np.asarray(theta, dtype=np.float64)
    k = c.shape[1]
    if t.shape != (k,):
        raise InputError(
            f"expected shape ({k},) (one weight per view), got {t.shape}", field="theta"
        )
    if not np.all(np.isfinite(t)) or np.any(t < 0) or not np.isclose(t.sum(), 1.0, atol=1e-9):
        raise InputError(f"expected non-negative weights summing to 1, got {t}", field="theta")
    return _fuse(c, t)


def _fuse(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Eq. 9 on checked costs (N, K, L) and weights (K,): the one arithmetic of both rules."""
    per_view = c.sum(axis=2) / c.shape[2]  # (1/|L|) sum_l
    return per_view @ t


def fuse_equal(costs: np.ndarray) -> np.ndarray:
    """Equal fusion of the views, paper eq. 7 (the HumanEva baseline).

    Parameters
    ----------
    costs : (N, K) or (N, K, L) ndarray
        ``-log p^l(y_t^(k) | x_i)``.

    Returns
    -------
    (N,) float64 ndarray
        ``(1/K) (1/|L|) sum_k sum_l costs[i, k, l]``; identical to
        ``fuse_weighted(costs, equal_weights(K))``.
    """
    c = _check_costs(costs)
    return _fuse(c, equal_weights(c.shape[1]))


def view_weights(estimate_costs: np.ndarray) -> np.ndarray:
    """Normalised view weights from the per-view errors of the frame's estimate, paper eq. 8.

    Parameters
    ----------
    estimate_costs : (K,) ndarray
        ``E_k ∝ -log p(y_t^(k) | x_t)``: the cost of the estimate ``x_t`` in each view,
        non-negative.

    Returns
    -------
    (K,) float64 ndarray
        ``theta_k = E_k / sum_k E_k``, summing to 1; larger for worse-matching views. Equal
        (``1/K``) when every ``E_k`` is 0.

    Raises
    ------
    InputError
        When ``estimate_costs`` is not a non-empty 1-D array of finite non-negative numbers.
    """
    e = np.asarray(estimate_costs, dtype=np.float64)
    if e.ndim != 1 or e.size == 0:
        raise InputError(f"expected shape (K,) with K >= 1, got {e.shape}", field="estimate_costs")
    if not np.all(np.isfinite(e)) or np.any(e < 0):
        raise InputError(f"expected finite non-negative errors, got {e}", field="estimate_costs")
    total = e.sum()
    if total <= 0.0:
        return equal_weights(e.size)
    return e / total


class ViewWeights:
    """The view weights ``theta_{k,t-1}`` carried from one frame to the next (Table I).

    Starts equal (so the first frame uses eq. 7); after each frame, :meth:`update` with the
    per-view costs of that frame's estimate sets the weights for the next frame (eq. 8), and
    :meth:`fuse` scores particles with them (eq. 9).

    Parameters
    ----------
    n_views : int
        K, the number of views.
    """

    def __init__(self, n_views: int) -> None:
        self._theta = equal_weights(n_views)

    @property
    def theta(self) -> np.ndarray:
        """Current weights, (K,) (a copy)."""
        return self._theta.copy()

    @property
    def n_views(self) -> int:
        return self._theta.size

    def fuse(self, costs: np.ndarray) -> np.ndarray:
        """Fused cost of (N, K) or (N, K, L) ``costs`` with the current weights, (N,) (eq. 9)."""
        return fuse_weighted(costs, self._theta)

    def update(self, estimate_costs: np.ndarray) -> np.ndarray:
        """Set the weights from the estimate's per-view costs ``E_k`` (eq. 8); returns them."""
        e = np.asarray(estimate_costs)
        if e.shape != (self.n_views,):
            raise InputError(
                f"expected shape ({self.n_views},) (one per view), got {e.shape}",
                field="estimate_costs",
            )
        self._theta = view_weights(e)
        return self.theta

    def reset(self) -> None:
        """Back to equal weights (e.g. when tracking restarts)."""
        self._theta = equal_weights(self.n_views)
