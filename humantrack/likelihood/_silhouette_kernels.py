"""Numba kernels of the silhouette likelihood (private: inputs are trusted, see
:mod:`humantrack.likelihood.silhouette` for the checked public wrapper)."""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel


@kernel(parallel=True, nogil=True)
def _overlap_counts(model_masks: np.ndarray, silhouette: np.ndarray) -> np.ndarray:
    """Pixel counts of every model mask against one silhouette.

    Parameters
    ----------
    model_masks : (N, P) uint8 ndarray of 0/1, C-contiguous
        Flattened model masks M_i (a bool array viewed as uint8).
    silhouette : (P,) uint8 ndarray of 0/1, C-contiguous
        Flattened observed silhouette S.

    Returns
    -------
    (N, 2) int64 ndarray
        ``[:, 0] = |M_i|`` and ``[:, 1] = |M_i and S|``.
    """
    n, p = model_masks.shape
    out = np.zeros((n, 2), dtype=np.int64)
    for i in nb.prange(n):
        area = np.int64(0)
        inter = np.int64(0)
        for j in range(p):
            m = np.int64(model_masks[i, j])
            area += m
            inter += m & np.int64(silhouette[j])
        out[i, 0] = area
        out[i, 1] = inter
    return out


@kernel(nogil=True)
def _bidirectional_costs(
    counts: np.ndarray, s_area: np.ndarray, w_m2i: float, w_i2m: float, out: np.ndarray
) -> None:
    """Bi-directional silhouette costs from counts, into ``out``.

    counts (N, K, 2) int64 ``(|M|, |M and S|)`` of each state in each view; s_area (K,) int64
    ``|S|`` of each view; out (N, K) float64 receives
    ``w_m2i * |M and not S| / |M| + w_i2m * |S and not M| / |S|``, with the first ratio 1 when
    ``|M| = 0`` and the second 0 when ``|S| = 0`` (the conventions of
    :mod:`humantrack.likelihood.silhouette`): the operations of the NumPy form (tested against
    it, to the bit) in one pass instead of ten array operations (5.5 against 19 us for 200
    states x 4 views, wrapper included).
    """
    n, k = out.shape
    for i in range(n):
        for v in range(k):
            m = float(counts[i, v, 0])
            inter = float(counts[i, v, 1])
            s = float(s_area[v])
            term1 = (m - inter) / m if m > 0.0 else 1.0
            term2 = (s - inter) / s if s > 0.0 else 0.0
            out[i, v] = w_m2i * term1 + w_i2m * term2
