"""Local refinement of a pose estimate on the tracking cost, with left-right swap moves.

After the last annealing layer the estimate (the weighted mean, eq. 4) is not a minimum of the
cost: the particles are too few to settle 32 entries at once. Gall et al. follow their
interacting simulated annealing with a local optimisation on the same energy;
:func:`refine_state` does it without gradients, as a batched coordinate pattern search (Hooke
and Jeeves' exploratory moves): every round scores ``x +- step_d e_d`` for every entry d in one
batch, then the best of three moves (the best single entry, the best entry of each partition
together, every improving entry together); a round without gain halves the steps.

A silhouette cannot tell a left leg from a right one. Once the legs have crossed over in the
estimate, no small step undoes it. ``swap_moves`` adds the estimate with the two legs' angles
exchanged (and the two arms', and both) as candidates before the rounds start: they are kept
when the cost of every view together prefers them.

References
----------
.. [1] J. Gall, B. Rosenhahn, T. Brox and H.-P. Seidel, "Optimization and filtering for human
   motion capture: a multi-layer framework", IJCV 87, 2010.
.. [2] R. Hooke and T. A. Jeeves, "'Direct search' solution of numerical and statistical
   problems", Journal of the ACM 8(2), 1961.
.. [3] V. Torczon, "On the convergence of pattern search algorithms", SIAM Journal on
   Optimization 7(1), 1997.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from humantrack.body.layout import DOF_NAMES, N_DOF
from humantrack.errors import InputError
from humantrack.tracking.apf import TrackingModel

__all__ = ["SWAPS", "swapped_states", "refine_state"]


def _swap_permutation(side: str) -> np.ndarray:
    """Permutation of the state entries exchanging the left and right ``side`` ("arm"/"leg")."""
    joints = ("shoulder", "elbow", "wrist") if side == "arm" else ("hip", "knee", "ankle")
    perm = np.arange(N_DOF)
    for i, name in enumerate(DOF_NAMES):
        joint = name.split("_")[0]
        if joint in joints and "_l_" in name:
            j = DOF_NAMES.index(name.replace("_l_", "_r_"))
            perm[i], perm[j] = j, i
    return perm


#: Entry permutations of the swap moves: legs exchanged, arms exchanged, both.
SWAPS: dict[str, np.ndarray] = {
    "legs": _swap_permutation("leg"),
    "arms": _swap_permutation("arm"),
}
SWAPS["both"] = SWAPS["legs"][SWAPS["arms"]]


def swapped_states(state: np.ndarray) -> np.ndarray:
    """``state`` (D,) with the legs', the arms' and both limbs' angles exchanged, (3, D).

    The angles are signed so that a positive value is the same anatomical motion on both sides
    (:mod:`humantrack.body.layout`), so an exchange puts each limb in the other's pose.
    """
    x = np.asarray(state, dtype=np.float64)
    if x.shape != (N_DOF,):
        raise InputError(f"state: expected shape ({N_DOF},), found {x.shape}")
    return np.stack([x[perm] for perm in SWAPS.values()])


def _cost(model: TrackingModel, states: np.ndarray) -> np.ndarray:
    cost = -np.asarray(model.log_likelihood(states), dtype=np.float64)
    valid = getattr(model, "valid", None)
    if valid is not None:
        cost = np.where(np.asarray(valid(states), dtype=bool), cost, np.inf)
    return cost


def refine_state(
    model: TrackingModel,
    starts: np.ndarray,
    steps: np.ndarray,
    iterations: int,
    groups: Sequence[np.ndarray],
    swap_moves: bool = False,
    expand: float = 1.0,
    expand_moved: bool = False,
) -> np.ndarray:
    """Lower the cost ``-log p(y|x)`` from the best of ``starts`` by a pattern search.

    Parameters
    ----------
    model : TrackingModel
        The frame's model (its ``log_likelihood``, limits and optional ``valid``).
    starts : (S, D) ndarray
        Candidate starting states (e.g. the weighted mean and the best particle); the one of
        lowest cost is refined.
    steps : (D,) ndarray
        First step of each entry (>= 0; 0 leaves the entry alone).
    iterations : int
        Rounds; each scores ``2 D + 2`` states in one batch.
    groups : sequence of (P_g,) int ndarray
        Partitions of the entries: one of the moves combines the best step of each.
    swap_moves : bool
        Also consider :func:`swapped_states` of the best start, first.
    expand : float
        Every step is multiplied by ``expand`` (>= 1) after a round that lowered the cost, as
        a generalised pattern search may coarsen its mesh after a success (Torczon). With 2, a
        success undoes one halving; 1 keeps the steps until a round fails.
    expand_moved : bool
        Grow only the steps of the entries the accepted move changed (the others keep theirs),
        so that an entry that keeps moving one way speeds up while the rest stay fine.

    Returns
    -------
    (D,) ndarray
        A state within the model's limits whose cost is no higher than any start's.
    """
    lower = np.asarray(model.lower, dtype=np.float64)
    upper = np.asarray(model.upper, dtype=np.float64)
    x0 = np.atleast_2d(np.asarray(starts, dtype=np.float64))
    step = np.asarray(steps, dtype=np.float64).copy()
    if x0.ndim != 2 or x0.shape[1] != lower.size or step.shape != (lower.size,):
        raise InputError(
            f"expected starts (S, {lower.size}) and steps ({lower.size},), found "
            f"{x0.shape} and {step.shape}"
        )
    if not np.all(np.isfinite(step) & (step >= 0)):
        raise InputError("steps: expected finite values >= 0")
    if not (np.isfinite(expand) and expand >= 1.0):
        raise InputError(f"expand: expected a finite factor >= 1, found {expand}")
    x0 = np.clip(x0, lower, upper)
    costs = _cost(model, x0)
    x = x0[int(np.argmin(costs))].copy()
    c = float(np.min(costs))
    if swap_moves:
        swaps = swapped_states(x)
        sc = _cost(model, np.clip(swaps, lower, upper))
        if np.min(sc) < c:
            x, c = np.clip(swaps[int(np.argmin(sc))], lower, upper), float(np.min(sc))
    dims = np.flatnonzero(step > 0)
    for _ in range(iterations):
        if dims.size == 0:
            break
        trial = np.repeat(x[None], 2 * dims.size, axis=0)
        trial[np.arange(dims.size), dims] += step[dims]
        trial[dims.size + np.arange(dims.size), dims] -= step[dims]
        np.clip(trial, lower, upper, out=trial)
        tc = _cost(model, trial)
        plus, minus = tc[: dims.size], tc[dims.size :]
        best_dir = np.where(plus <= minus, 1.0, -1.0)
        best_cost = np.minimum(plus, minus)
        gain = c - best_cost
        if not np.any(gain > 0):
            step *= 0.5
            continue
        move = np.zeros_like(x)
        move[dims] = best_dir * step[dims]
        single = trial[int(np.argmin(tc))]
        per_group = x.copy()
        improving = x.copy()
        gain_of = dict(zip(dims.tolist(), gain.tolist(), strict=True))
        for index in groups:
            members = [d for d in index.tolist() if d in gain_of and gain_of[d] > 0]
            if members:
                top = max(members, key=gain_of.__getitem__)
                per_group[top] += move[top]
                improving[members] += move[members]
        combos = np.clip(np.stack([per_group, improving]), lower, upper)
        cc = _cost(model, combos)
        options = [(float(np.min(tc)), single), (float(cc[0]), combos[0])]
        options.append((float(cc[1]), combos[1]))
        best_c, best_x = min(options, key=lambda o: o[0])
        if best_c < c:
            if expand_moved:
                step[best_x != x] *= expand
            else:
                step *= expand
            x, c = best_x.copy(), best_c
        else:
            step *= 0.5
    return x
