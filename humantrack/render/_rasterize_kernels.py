"""Numba kernels of the model rasteriser (wrapped by :mod:`humantrack.render.rasterize`).

The cones are projected and their rows found by the shared kernels of :mod:`humantrack.cones`
(cameras packed by :func:`~humantrack.cones.camera_parameters`). The kernels trust their inputs:
the wrappers check shapes and dtypes.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel
from humantrack.cones import NEAR_MM, compose, cone_extent, index_span, local_rings, project_rings


@kernel(error_model="numpy")
def _downsample_2(mask: np.ndarray, out: np.ndarray) -> None:
    """out[r, c] = at least 2 of the 2 x 2 block of mask at (2r, 2c) are set; mask (H, W) uint8
    0/1 (a bool mask as bytes), out (H // 2, W // 2) uint8 (the scale is fixed so the block's
    reads are unrolled: 4 times faster than NumPy's strided adds)."""
    h, w = out.shape
    for r in range(h):
        a = mask[2 * r]
        b = mask[2 * r + 1]
        for c in range(w):
            out[r, c] = (a[2 * c] + a[2 * c + 1] + b[2 * c] + b[2 * c + 1]) >= 2


@kernel(error_model="numpy")
def _downsample_4(mask: np.ndarray, out: np.ndarray) -> None:
    """out[r, c] = at least 8 of the 4 x 4 block of mask at (4r, 4c) are set (as
    :func:`_downsample_2`)."""
    h, w = out.shape
    for r in range(h):
        for c in range(w):
            total = 0
            for i in range(4):
                row = mask[4 * r + i]
                total += row[4 * c] + row[4 * c + 1] + row[4 * c + 2] + row[4 * c + 3]
            out[r, c] = total >= 8


@kernel(parallel=True)
def _rasterize(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cam: np.ndarray,
    f: float,
    ring: np.ndarray,
    labels: bool,
    out: np.ndarray,
) -> None:
    """Rasterise every part of every state.

    rot (N, P, 3, 3), org (N, P, 3); ends (P, 2, 3); axes (P, 2, 3); radii (P, 2, 2);
    out (N, h, w) uint8, zeroed by the caller. With ``labels`` false every covered pixel is 1;
    with ``labels`` true pixels get part index + 1, nearer parts (by mean ring depth) drawn last.
    A part with a ring point nearer than NEAR_MM is not drawn.
    """
    n_states, n_parts = rot.shape[0], rot.shape[1]
    k = ring.shape[0]
    h, w = out.shape[1], out.shape[2]
    local = local_rings(ends, axes, radii, ring)
    for s in nb.prange(n_states):
        mt = np.empty(12)
        pts = np.empty((3, 2 * k))
        lo = np.full((n_parts, h), np.inf)
        hi = np.full((n_parts, h), -np.inf)
        first = np.empty(2 * k, dtype=np.int64)
        last = np.empty(2 * k, dtype=np.int64)
        turns = np.empty(k)
        rows = np.empty((n_parts, 2), dtype=np.int64)
        depths = np.zeros(n_parts)
        for p in range(n_parts):
            compose(rot[s, p], org[s, p], cam, mt)
            near, vmin, vmax = project_rings(mt, local[p], cam, f, pts)
            if labels:
                depths[p] = pts[2].mean()
            if near < NEAR_MM:
                rows[p, 0], rows[p, 1] = 0, -1
            else:
                rows[p, 0], rows[p, 1] = cone_extent(
                    pts, k, vmin, vmax, h, lo[p], hi[p], first, last, turns
                )
        order = np.argsort(-depths) if labels else np.arange(n_parts)
        for i in range(n_parts):
            p = order[i]
            value = p + 1 if labels else 1
            for r in range(rows[p, 0], rows[p, 1] + 1):
                c0, c1 = index_span(lo[p, r], hi[p, r], w)
                for c in range(c0, c1 + 1):
                    out[s, r, c] = value
