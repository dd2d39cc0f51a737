"""Numba kernel of the HSV shadow test of eq. 6 (Liu et al., 2.2; Cucchiara et al. 2003).

Wrapped by :func:`humantrack.silhouette.shadow.shadow_mask` and ``shadow_mask_hsv``.

The kernel trusts its inputs: the wrapper checks shapes and dtypes and allocates the output.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel

#: Hue period of OpenCV's 8-bit HSV (H in 0-179, 2 degrees per unit).
HUE_PERIOD = 180


@kernel(parallel=True)
def _shadow_test(
    hsv_image: np.ndarray,
    hsv_background: np.ndarray,
    foreground: np.ndarray,
    omega: float,
    epsilon: float,
    tau_s: float,
    tau_h: float,
    out: np.ndarray,
) -> None:
    """Per-pixel decision of eq. 6 on OpenCV 8-bit HSV.

    hsv_image, hsv_background (H, W, 3) uint8 (H 0-179, S and V 0-255); foreground (H, W)
    bool; out (H, W) bool, written. A pixel is shadow when it is foreground, ``V_B > 0``,
    ``omega <= V_I / V_B <= epsilon`` (float64 quotient), ``S_I - S_B <= tau_s`` and
    ``min(|H_I - H_B|, 180 - |H_I - H_B|) <= tau_h``. Parallel over rows.
    """
    height = hsv_image.shape[0]
    width = hsv_image.shape[1]
    for r in nb.prange(height):
        for c in range(width):
            # Branch-free (2.5x faster on random masks); max(V_B, 1) only avoids dividing by
            # zero: the V_B > 0 term rejects those pixels.
            v_b = np.float64(hsv_background[r, c, 2])
            ratio = np.float64(hsv_image[r, c, 2]) / max(v_b, 1.0)
            ds = np.int64(hsv_image[r, c, 1]) - np.int64(hsv_background[r, c, 1])
            dh = abs(np.int64(hsv_image[r, c, 0]) - np.int64(hsv_background[r, c, 0]))
            dh = min(dh, HUE_PERIOD - dh)
            out[r, c] = (
                foreground[r, c]
                & (v_b > 0.0)
                & (omega <= ratio)
                & (ratio <= epsilon)
                & (ds <= tau_s)
                & (dh <= tau_h)
            )
