"""The baseline's risk factor delta (eq. 5), tuned per camera from the true cast shadows.

The HumanEva toolbox's deltas were tuned by hand per camera so that shadows vanish. A studio
sequence knows its cast-shadow masks, so :func:`calibrate_baseline_delta` does that tuning with
the truth: per camera, the smallest delta (on a grid of powers of 10) that removes at least 90% of
the cast-shadow pixels on the first frames. It needs ground truth, so it is an upper bound of
what the baseline can do, not a setting for real footage.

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

__all__ = ["DELTA_GRID", "SHADOW_SUPPRESSION", "calibrate_baseline_delta"]

#: Candidate baseline deltas (log10), and the share of shadow pixels they must remove.
DELTA_GRID = tuple(
    float(x) for x in [*range(0, 100, 5), *range(100, 1000, 25), *range(1000, 20001, 250)]
)
SHADOW_SUPPRESSION = 0.9


def calibrate_baseline_delta(
    seq: SequenceFolder,
    backgrounds: dict[str, ViewBackground],
    frames: int = 10,
) -> tuple[float, ...]:
    """Per camera, the smallest log10 delta removing 90% of true cast-shadow pixels.

    Uses the first ``frames`` frames with ground-truth shadows (see the module notes).
    """
    thresholds = {c: [] for c in seq.camera_names}
    for frame in seq.frames(0, frames):
        for cam in seq.camera_names:
            truth = seq.ground_truth_mask(cam, frame.index, "shadows")
            if truth is None or not truth.any():
                continue
            logp = log_likelihood(frame.images[cam], backgrounds[cam].model)[truth]
            thresholds[cam].append(logp)
    out = []
    for cam in seq.camera_names:
        if not thresholds[cam]:
            out.append(DELTA_GRID[-1])
            continue
        logp = np.concatenate(thresholds[cam])
        chosen = DELTA_GRID[-1]
        for d in DELTA_GRID:
            if np.mean(logp >= log_threshold(d)) >= SHADOW_SUPPRESSION:
                chosen = d
                break
        out.append(chosen)
    return tuple(out)
