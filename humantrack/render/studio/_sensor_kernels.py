"""Numba kernel of the studio sensor (wrapped by :func:`humantrack.render.studio.sensor.expose`)."""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel


@kernel(parallel=True)
def _mosaic_expose(
    radiance: np.ndarray,
    gain: float,
    lut: np.ndarray,
    read_var: float,
    shot_var: float,
    noise: np.ndarray,
    out: np.ndarray,
) -> None:
    """Expose an RGGB Bayer mosaic.

    radiance (H, W, 3) linear RGB; lut (K + 1,) response ``255 x^(1/gamma)`` sampled at
    ``x = i / K``, interpolated linearly; noise (H, W) standard normal draws; out (H, W) uint8.
    Pixel (r, c) keeps channel R on even rows and columns, B on odd rows and columns, G elsewhere.
    """
    h, w = out.shape
    k = lut.shape[0] - 1
    for r in nb.prange(h):
        for c in range(w):
            ch = 1
            if r % 2 == 0 and c % 2 == 0:
                ch = 0
            elif r % 2 == 1 and c % 2 == 1:
                ch = 2
            x = radiance[r, c, ch] * gain
            x = min(max(x, 0.0), 1.0) * k
            i = min(int(x), k - 1)
            f = x - i
            v = lut[i] + f * (lut[i + 1] - lut[i])
            v += np.sqrt(read_var + shot_var * v) * noise[r, c]
            out[r, c] = np.uint8(min(max(np.rint(v), 0.0), 255.0))
