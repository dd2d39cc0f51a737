"""Numba kernels of the cross-view agreement (private: inputs are trusted; the checked wrapper
is :func:`humantrack.silhouette.view_agreement.agreeing_silhouettes`).

Camera parameters come packed as :func:`humantrack.cones.camera_parameters` packs them, one row
per view, ``(K, 22)``. Each view's evidence is the summed-area table of its foreground (plus
the pixels whose background is unknown), ``(K, Hmax + 1, Wmax + 1)`` int32 with view k's table
in its top-left ``(H_k + 1, W_k + 1)`` corner, so that one box sum tells whether any foreground
pixel lies within a voxel's footprint.
"""

from __future__ import annotations

import math

import numpy as np

from humantrack._jit import kernel
from humantrack.cones import NEAR_MM, project_world


@kernel(inline="always")
def _footprint(
    cam: np.ndarray, x: float, y: float, z: float, radius_mm: float, h: int, w: int
) -> tuple[int, int, int, int, int]:
    """A voxel's footprint in one view: ``(state, r0, r1, c0, c1)``, the pixel box (inclusive,
    clipped to the image) of half size ``ceil(fx * radius_mm / depth)`` around the pixel its
    centre projects to. ``state`` is 0 when the centre is behind the camera or outside the
    image (the view does not see the voxel), else 1."""
    u, v, depth = project_world(cam, x, y, z, 1.0)
    if depth < NEAR_MM or u < -0.5 or v < -0.5 or u >= w - 0.5 or v >= h - 0.5:
        return 0, 0, 0, 0, 0
    r = int(math.ceil(cam[0] * radius_mm / depth))
    c = int(math.floor(u + 0.5))
    row = int(math.floor(v + 0.5))
    return 1, max(row - r, 0), min(row + r, h - 1), max(c - r, 0), min(c + r, w - 1)


@kernel
def vote_points(
    points: np.ndarray,
    cams: np.ndarray,
    tables: np.ndarray,
    sizes: np.ndarray,
    radius_mm: float,
    missing: int,
    cover: float,
    misses_out: np.ndarray,
) -> None:
    """Count, for every voxel centre of ``points`` (N, 3), the views that see it but show too
    little foreground in its footprint (``radius_mm``: its bounding sphere's radius): fewer
    pixels than ``cover`` times the footprint's area, and never none.

    ``misses_out`` (N,) int8 gets the count when at least two views see the voxel, at least
    two show foreground in its footprint and at most ``missing`` show none; otherwise
    ``missing + 1`` (the count stops there). cams (K, 22), tables (K, Hmax + 1, Wmax + 1)
    int32 summed-area tables, sizes (K, 2) int64 rows and columns.
    """
    n_views = cams.shape[0]
    for p in range(points.shape[0]):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        seen = 0
        votes = 0
        misses = 0
        for k in range(n_views):
            state, r0, r1, c0, c1 = _footprint(
                cams[k], x, y, z, radius_mm, sizes[k, 0], sizes[k, 1]
            )
            if state == 0:
                continue
            seen += 1
            t = tables[k]
            count = t[r1 + 1, c1 + 1] - t[r0, c1 + 1] - t[r1 + 1, c0] + t[r0, c0]
            if count > 0 and count >= cover * (r1 - r0 + 1) * (c1 - c0 + 1):
                votes += 1
            else:
                misses += 1
                if misses > missing:
                    break
        ok = seen >= 2 and votes >= 2 and misses <= missing
        misses_out[p] = misses if ok else missing + 1


@kernel
def footprint_radii(
    points: np.ndarray,
    cams: np.ndarray,
    sizes: np.ndarray,
    radius_mm: float,
    out: np.ndarray,
    bounds: np.ndarray,
) -> None:
    """Write, at the pixel each voxel centre of ``points`` (M, 3) projects to in each view that
    sees it, the largest footprint half size r (px, at least 1 for a positive radius) of the
    voxels there, into ``out`` (K, Hmax, Wmax) int32, zero elsewhere. Dilating the pixels of
    each r by a square of side ``2 r + 1`` paints every footprint box as
    :func:`vote_points` takes it, clipped to the image. ``bounds`` (K, 5) int64 gets, per
    view, the first and last row and column written and the largest r (left as given for a
    view that sees no point: start it at ``(big, -1, big, -1, 0)``)."""
    for p in range(points.shape[0]):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        for k in range(cams.shape[0]):
            u, v, depth = project_world(cams[k], x, y, z, 1.0)
            h, w = sizes[k, 0], sizes[k, 1]
            if depth < NEAR_MM or u < -0.5 or v < -0.5 or u >= w - 0.5 or v >= h - 0.5:
                continue
            r = int(math.ceil(cams[k, 0] * radius_mm / depth))
            c = int(math.floor(u + 0.5))
            row = int(math.floor(v + 0.5))
            if r > out[k, row, c]:
                out[k, row, c] = r
            bounds[k, 0] = min(bounds[k, 0], row)
            bounds[k, 1] = max(bounds[k, 1], row)
            bounds[k, 2] = min(bounds[k, 2], c)
            bounds[k, 3] = max(bounds[k, 3], c)
            bounds[k, 4] = max(bounds[k, 4], r)
