"""A motion prior learned from motion capture: the full covariance of the per-frame step.

The paper's diffusion (eq. 2) is ``N(x, Sigma^2)`` with a diagonal ``Sigma``. Joints do not move
independently: in a stride the hip and the knee of one leg flex together, the two hips swing in
opposition and the arms counter the legs. :class:`MotionPrior` keeps that structure as the
covariance of the frame-to-frame change of retargeted states, so that a diffusion drawn from it
proposes the joint motions people make (the prediction of Sidenbladh, Black and Fleet learns the
same kind of statistics from motion capture, and Deutscher and Reid's ``Sigma`` is a diagonal
form of it). It is learned from whatever motion capture is given; the experiment gives it the
bundled clips other than the one tracked, so a clip is never tracked with its own motion.

References
----------
.. [1] H. Sidenbladh, M. J. Black and D. J. Fleet, "Stochastic tracking of 3D human figures
   using 2D image motion", ECCV 2000.
.. [2] J. Deutscher and I. Reid, "Articulated body motion capture by stochastic search",
   International Journal of Computer Vision, vol. 61, no. 2, pp. 185-205, 2005.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from humantrack.body.layout import N_DOF
from humantrack.errors import InputError

__all__ = ["MotionPrior", "learn_motion_prior", "step_moments", "prior_from_moments"]


@dataclass(frozen=True)
class MotionPrior:
    """Gaussian prior on the per-frame step of the state, ``x_t - x_{t-1} ~ N(0, C)``.

    Attributes
    ----------
    covariance : (D, D) ndarray
        ``C``, symmetric positive definite (mm^2, rad^2 and their products).
    """

    covariance: np.ndarray

    def __post_init__(self) -> None:
        c = np.asarray(self.covariance, dtype=np.float64)
        if c.ndim != 2 or c.shape[0] != c.shape[1] or not np.all(np.isfinite(c)):
            raise InputError(f"covariance: expected a finite (D, D) array, found {c.shape}")
        if not np.allclose(c, c.T):
            raise InputError("covariance: expected a symmetric matrix")
        try:
            np.linalg.cholesky(c)
        except np.linalg.LinAlgError:
            raise InputError("covariance: expected a positive definite matrix") from None
        object.__setattr__(self, "covariance", c)

    @property
    def std(self) -> np.ndarray:
        """(D,) standard deviation of each state entry's step (the diagonal ``Sigma``)."""
        return np.sqrt(np.diag(self.covariance))

    def cholesky(self, index: np.ndarray | None = None) -> np.ndarray:
        """Lower-triangular ``L`` with ``L L^T`` the covariance of the entries ``index``.

        Parameters
        ----------
        index : (P,) int ndarray, optional
            State entries (a partition); default all. The block is the marginal covariance of
            those entries.

        Returns
        -------
        (P, P) ndarray
            Standard normal draws ``z`` (N, P) become steps ``z @ L.T``.
        """
        c = self.covariance if index is None else self.covariance[np.ix_(index, index)]
        return np.linalg.cholesky(c)


def learn_motion_prior(
    states: np.ndarray | Sequence[np.ndarray],
    gain: float = 2.0,
    floor: float = 0.01,
    shrink: float = 0.2,
) -> MotionPrior:
    """Learn the step covariance from state sequences of motion capture.

    ``C = gain^2 ((1 - shrink) S + shrink diag(S))`` where ``S`` is the second moment of the
    frame-to-frame change ``mean(d d^T)`` pooled over the sequences (no mean removed, as for
    :func:`~humantrack.tracking.body_model.sigma_from_states`: the filter has no velocity
    term, so a particle must cover the whole step). The two horizontal translations share the
    mean squared horizontal step and are decorrelated from everything else (the direction of
    travel is arbitrary). Each variance is at least ``floor^2``. With ``shrink = 1`` the
    diagonal is ``sigma_from_states(states, gain, floor) ** 2``.

    Parameters
    ----------
    states : (T, D) ndarray or sequence of them
        Retargeted states at the tracker's frame rate (T >= 2 each).
    gain : float
        Multiplier of the standard deviations (default 2).
    floor : float
        Smallest standard deviation (mm or rad).
    shrink : float
        Share, in [0, 1], of the off-diagonal moments removed (shrinkage towards the diagonal
        keeps the estimate well conditioned on a few clips).

    Returns
    -------
    MotionPrior
    """
    seqs = [states] if isinstance(states, np.ndarray) else list(states)
    if not seqs:
        raise InputError("states: expected at least one sequence")
    return prior_from_moments([step_moments(x) for x in seqs], gain, floor, shrink)


def step_moments(states: np.ndarray) -> tuple[np.ndarray, int]:
    """Second moment of the frame-to-frame change of one state sequence.

    Parameters
    ----------
    states : (T, D) ndarray
        Retargeted states at the tracker's frame rate, T >= 2.

    Returns
    -------
    moment : (D, D) ndarray
        ``mean(d d^T)`` over the T - 1 steps ``d``.
    steps : int
        T - 1, the weight of this sequence when sequences are pooled.
    """
    x = np.asarray(states, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != N_DOF or len(x) < 2 or not np.all(np.isfinite(x)):
        raise InputError(f"states: expected finite (T >= 2, {N_DOF}) arrays, got {x.shape}")
    d = np.diff(x, axis=0)
    return d.T @ d / len(d), len(d)


def prior_from_moments(
    moments: Sequence[tuple[np.ndarray, int]],
    gain: float = 2.0,
    floor: float = 0.01,
    shrink: float = 0.2,
) -> MotionPrior:
    """The prior of :func:`learn_motion_prior` from per-sequence :func:`step_moments`, pooled
    with the sequences' step counts as weights (the same result as from the states)."""
    if not moments:
        raise InputError("moments: expected at least one sequence")
    if not (gain > 0 and floor > 0 and 0.0 <= shrink <= 1.0):
        raise InputError(
            f"expected gain > 0, floor > 0, 0 <= shrink <= 1; found {gain}, {floor}, {shrink}"
        )
    total = sum(int(n) for _, n in moments)
    s = sum(np.asarray(m, dtype=np.float64) * int(n) for m, n in moments) / total
    if s.shape != (N_DOF, N_DOF):
        raise InputError(f"moments: expected ({N_DOF}, {N_DOF}) matrices, found {s.shape}")
    horizontal = 0.5 * (s[0, 0] + s[1, 1])
    s[0, :] = s[:, 0] = s[1, :] = s[:, 1] = 0.0
    s[0, 0] = s[1, 1] = 2.0 * horizontal  # |step|^2 per axis, as sigma_from_states
    diag = np.maximum(np.diag(s), floor**2)
    s = (1.0 - shrink) * s
    s[np.diag_indices_from(s)] = diag
    return MotionPrior(gain**2 * s)
