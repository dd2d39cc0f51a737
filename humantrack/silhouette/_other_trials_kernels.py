"""Numba kernel of the trials' vote (:mod:`humantrack.silhouette.other_trials`).

``_match_counts``
    Per pixel, how many of a trial's frames match a candidate background: every channel of
    the frame, brought to the candidate's exposure by a per-frame lookup table, within the
    pixel's tolerance of the candidate. The same float32 arithmetic as the NumPy expression
    ``np.abs(level - candidate).max(axis=2) <= tolerance`` it replaces, one pass over the
    frames instead of a temporary array per frame and a reduction over the short channel axis.

The kernel trusts its inputs: the wrapper checks shapes and dtypes and allocates the output.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel


@kernel(parallel=True)
def _match_counts(
    frames: np.ndarray,
    luts: np.ndarray,
    candidate: np.ndarray,
    tolerance: np.ndarray,
    counts: np.ndarray,
) -> None:
    """Frames that match the candidate at every pixel.

    frames (S, H, W, 3) uint8; luts (S, 256, 3) uint8, frame t's level v of channel ch is
    ``luts[t, v, ch]``; candidate (H, W, 3) float32; tolerance (H, W) float32; counts (H, W)
    int32, written: the number of frames t with ``|luts[t, frames[t, r, c, ch], ch] -
    candidate[r, c, ch]| <= tolerance[r, c]`` for all three channels (float32). Parallel over
    rows.
    """
    n_frames, height, width = frames.shape[0], frames.shape[1], frames.shape[2]
    for r in nb.prange(height):
        for c in range(width):
            tol = tolerance[r, c]
            n = 0
            for t in range(n_frames):
                ok = True
                for ch in range(3):
                    level = np.float32(luts[t, frames[t, r, c, ch], ch])
                    # Written as "not <=" so that a NaN candidate or tolerance never matches.
                    if not np.float32(abs(level - candidate[r, c, ch])) <= tol:
                        ok = False
                        break
                if ok:
                    n += 1
            counts[r, c] = n
