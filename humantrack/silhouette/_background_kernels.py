"""Numba kernel of the background mixture density, the left side of eq. 5 (Liu et al., 2.2).

Wrapped by :func:`humantrack.silhouette.background.log_likelihood`; the density is the HumanEva
toolbox's equal-weight mixture of diagonal RGB Gaussians (``BackgroundSubtraction.m``).

The kernel trusts its inputs: the wrapper checks shapes and dtypes and allocates the output.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel

#: exp(-40) < 2^-53: a term this far below the running maximum cannot change a float64 sum >= 1.
_NEGLIGIBLE = 40.0


@kernel(parallel=True)
def _mixture_log_likelihood(
    image: np.ndarray,
    means: np.ndarray,
    precisions: np.ndarray,
    log_norms: np.ndarray,
    out: np.ndarray,
) -> None:
    """Natural log of an equal-weight mixture of diagonal RGB Gaussians, per pixel.

    image (H, W, 3) uint8; means and precisions (1 / variance) (K, H, W, 3) float32;
    log_norms (K, H, W) float32, ``-ln K - 1.5 ln(2 pi) - 0.5 sum_c ln variance``; out (H, W)
    float32, written. Component k contributes ``log_norms[k] - 0.5 sum_c d_c^2 precisions[k, c]``;
    components are combined by a running log-sum-exp (terms more than 40 below the running
    maximum are skipped: they cannot change the float64 sum), so nothing underflows however far
    a pixel lies from the model. Parallel over rows.
    """
    n_comp = means.shape[0]
    height = image.shape[0]
    width = image.shape[1]
    for r in nb.prange(height):
        for c in range(width):
            top = -np.inf
            acc = 0.0
            for k in range(n_comp):
                q = 0.0
                for ch in range(3):
                    d = np.float64(image[r, c, ch]) - np.float64(means[k, r, c, ch])
                    q += d * d * np.float64(precisions[k, r, c, ch])
                lk = np.float64(log_norms[k, r, c]) - 0.5 * q
                if lk > top:
                    if top - lk > -_NEGLIGIBLE:
                        acc = acc * np.exp(top - lk) + 1.0
                    else:
                        acc = 1.0
                    top = lk
                elif lk - top > -_NEGLIGIBLE:
                    acc += np.exp(lk - top)
            if acc == 1.0:
                out[r, c] = top
            else:
                out[r, c] = top + np.log(acc)
