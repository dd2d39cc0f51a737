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


@kernel(inline="always")
def _log_density(
    image: np.ndarray,
    r: int,
    c: int,
    means: np.ndarray,
    precisions: np.ndarray,
    log_norms: np.ndarray,
    mr: int,
    mc: int,
) -> float:
    """The log density of ``_mixture_log_likelihood`` for pixel (r, c) of ``image`` under the
    model's pixel (mr, mc), float64, the same operations in the same order."""
    top = -np.inf
    acc = 0.0
    for k in range(means.shape[0]):
        q = 0.0
        for ch in range(3):
            d = np.float64(image[r, c, ch]) - np.float64(means[k, mr, mc, ch])
            q += d * d * np.float64(precisions[k, mr, mc, ch])
        lk = np.float64(log_norms[k, mr, mc]) - 0.5 * q
        if lk > top:
            if top - lk > -_NEGLIGIBLE:
                acc = acc * np.exp(top - lk) + 1.0
            else:
                acc = 1.0
            top = lk
        elif lk - top > -_NEGLIGIBLE:
            acc += np.exp(lk - top)
    if acc == 1.0:
        return top
    return top + np.log(acc)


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
    height = image.shape[0]
    width = image.shape[1]
    for r in nb.prange(height):
        for c in range(width):
            out[r, c] = _log_density(image, r, c, means, precisions, log_norms, r, c)


@kernel(parallel=True)
def _mixture_foreground_frames(
    frames: np.ndarray,
    means: np.ndarray,
    precisions: np.ndarray,
    log_norms: np.ndarray,
    threshold: np.float32,
    out: np.ndarray,
) -> None:
    """eq. 5's foreground of every frame of a stack: ``float32(log p_bg) < threshold``.

    frames (S, H, W, 3) uint8; means, precisions and log_norms as for
    ``_mixture_log_likelihood``; threshold float32 (NumPy compares a float32 array with a
    Python float in float32); out (S, H, W) bool, written. The log density is that kernel's,
    rounded to float32 as it stores it, so each mask equals ``_mixture_log_likelihood``'s
    output compared with the threshold. One launch for all frames, parallel over the S x H
    rows: a launch per frame costs more than the frame when the cores are shared.
    """
    n_frames, height, width = frames.shape[0], frames.shape[1], frames.shape[2]
    for i in nb.prange(n_frames * height):
        t = i // height
        r = i % height
        frame = frames[t]
        for c in range(width):
            value = np.float32(_log_density(frame, r, c, means, precisions, log_norms, r, c))
            out[t, r, c] = value < threshold
