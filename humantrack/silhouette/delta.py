"""The baseline's risk factor delta (eq. 5), tuned per camera to remove the cast shadows.

The HumanEva toolbox's deltas were tuned by hand per camera so that shadows vanish. The rule
here (:func:`delta_removing`): per camera, the smallest delta (on a grid of powers of 10) that
removes at least 90% of a set of shadow pixels. Two sets are used:

- the true cast-shadow masks of a studio sequence (:func:`calibrate_baseline_delta`). This
  needs ground truth, so it is an *upper bound* of what the baseline can do, not a setting for
  real footage;
- shadow samples found without ground truth (:mod:`humantrack.silhouette.calibrate`), used
  wherever no truth exists.

References
----------
.. [1] L. Sigal, A. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87, 2010.
"""

from __future__ import annotations

import numpy as np

from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.silhouette.background import log_likelihood, log_threshold
from humantrack.silhouette.chain import ViewBackground

__all__ = ["DELTA_GRID", "SHADOW_SUPPRESSION", "delta_removing", "calibrate_baseline_delta"]

#: Candidate baseline deltas (log10), and the share of shadow pixels they must remove.
DELTA_GRID = tuple(
    float(x) for x in [*range(0, 100, 5), *range(100, 1000, 25), *range(1000, 20001, 250)]
)
SHADOW_SUPPRESSION = 0.9


def delta_removing(log_likelihoods: np.ndarray, share: float = SHADOW_SUPPRESSION) -> float:
    """The smallest log10 delta of :data:`DELTA_GRID` that turns ``share`` of the pixels into
    background (eq. 5: a pixel is background where its likelihood reaches the threshold).

    Parameters
    ----------
    log_likelihoods : (N,) ndarray
        log10 background likelihood of the shadow pixels (``background.log_likelihood``).
    share : float
        Fraction to remove.

    Returns
    -------
    float
        log10 delta; the grid's largest when none suffices or there are no pixels.
    """
    logp = np.asarray(log_likelihoods, dtype=np.float64).ravel()
    if logp.size == 0:
        return DELTA_GRID[-1]
    for d in DELTA_GRID:
        if np.mean(logp >= log_threshold(d)) >= share:
            return d
    return DELTA_GRID[-1]


def calibrate_baseline_delta(
    seq: SequenceFolder,
    backgrounds: dict[str, ViewBackground],
    frames: int = 10,
) -> tuple[float, ...]:
    """Per camera, the smallest log10 delta removing 90% of true cast-shadow pixels.

    Uses the first ``frames`` frames with ground-truth shadows (see the module notes): an
    upper bound of the baseline, for sequences that have the truth.

    Parameters
    ----------
    seq : humantrack.io.sequence.Sequence
    backgrounds : dict of camera name to ViewBackground
    frames : int

    Returns
    -------
    tuple of float
        log10 delta per camera, in ``seq.camera_names`` order.
    """
    thresholds = {c: [] for c in seq.camera_names}
    for frame in seq.frames(0, frames):
        for cam in seq.camera_names:
            truth = seq.ground_truth_mask(cam, frame.index, "shadows")
            if truth is None or not truth.any():
                continue
            logp = log_likelihood(frame.images[cam], backgrounds[cam].model)[truth]
            thresholds[cam].append(logp)
    return tuple(
        delta_removing(np.concatenate(thresholds[c])) if thresholds[c] else DELTA_GRID[-1]
        for c in seq.camera_names
    )
