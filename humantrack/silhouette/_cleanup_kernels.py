"""Numba kernels of the silhouette post-processing (wrapped by :mod:`~humantrack.silhouette.cleanup`
and :func:`humantrack.silhouette.chain.refine_by_region`).

Images are indexed ``[row, col]``; the kernels trust their inputs (the wrappers check dtypes
and shapes).
"""

from __future__ import annotations

import numpy as np

from humantrack._jit import kernel


@kernel
def _keep_large_components(
    mask: np.ndarray, min_area: int, eight: bool, stack: np.ndarray, out: np.ndarray
) -> None:
    """Set ``out`` on the connected components of ``mask`` with ``min_area`` pixels or more.

    mask (H, W) uint8 0/1 is consumed (every visited pixel is set to 0); stack (H * W,) int32
    is scratch; out (H, W) bool must be all False on entry. Components are 4-connected, or
    8-connected when ``eight``. Each component is flooded breadth-first from its first pixel
    in raster order; its pixels are then in ``stack[:n]``.
    """
    h, w = mask.shape
    for r0 in range(h):
        for c0 in range(w):
            if mask[r0, c0] == 0:
                continue
            mask[r0, c0] = 0
            stack[0] = r0 * w + c0
            n = 1
            head = 0
            while head < n:
                idx = stack[head]
                head += 1
                r = idx // w
                c = idx - r * w
                for dr in range(-1, 2):
                    rr = r + dr
                    if rr < 0 or rr >= h:
                        continue
                    for dc in range(-1, 2):
                        if dr == 0 and dc == 0:
                            continue
                        if not eight and dr != 0 and dc != 0:
                            continue
                        cc = c + dc
                        if cc < 0 or cc >= w or mask[rr, cc] == 0:
                            continue
                        mask[rr, cc] = 0
                        stack[n] = rr * w + cc
                        n += 1
            if n >= min_area:
                for k in range(n):
                    idx = stack[k]
                    r = idx // w
                    out[r, idx - r * w] = True


@kernel
def _component_boxes(labels: np.ndarray, n: int) -> np.ndarray:
    """Bounding box and area of labels ``1 .. n - 1`` of a label image.

    labels (H, W) int32 with values in ``0 .. n - 1`` (0 is the background, as
    ``cv2.connectedComponents`` returns it). Returns (n, 5) int64 rows ``left, top, right,
    bottom, area`` (right and bottom exclusive); row 0 and labels without pixels hold ``W, H,
    0, 0, 0``.
    """
    h, w = labels.shape
    out = np.zeros((n, 5), dtype=np.int64)
    out[:, 0] = w
    out[:, 1] = h
    for r in range(h):
        for c in range(w):
            k = labels[r, c]
            if k == 0:
                continue
            if c < out[k, 0]:
                out[k, 0] = c
            if r < out[k, 1]:
                out[k, 1] = r
            if c + 1 > out[k, 2]:
                out[k, 2] = c + 1
            if r + 1 > out[k, 3]:
                out[k, 3] = r + 1
            out[k, 4] += 1
    return out
