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
def vote_voxels(
    origin: np.ndarray,
    step: float,
    dims: np.ndarray,
    cams: np.ndarray,
    tables: np.ndarray,
    sizes: np.ndarray,
    radius_mm: float,
    missing: int,
    misses_out: np.ndarray,
) -> None:
    """Count, for every voxel, the views that see it but show no foreground in its footprint.

    Voxel ``(i, j, l)`` of the grid ``origin + step * (i, j, l)``, ``dims`` (3,) int64 cells,
    sits at flat index ``(i * dims[1] + j) * dims[2] + l`` of ``misses_out`` (N,) int8. The
    count is written when at least two views see the voxel, at least two show foreground in its
    footprint and at most ``missing`` show none; otherwise the voxel gets ``missing + 1`` (the
    count stops there). cams (K, 22), tables (K, Hmax + 1, Wmax + 1) int32 summed-area tables,
    sizes (K, 2) int64 rows and columns.
    """
    n_views = cams.shape[0]
    for i in range(dims[0]):
        x = origin[0] + step * i
        for j in range(dims[1]):
            y = origin[1] + step * j
            for m in range(dims[2]):
                zz = origin[2] + step * m
                seen = 0
                votes = 0
                misses = 0
                for k in range(n_views):
                    state, r0, r1, c0, c1 = _footprint(
                        cams[k], x, y, zz, radius_mm, sizes[k, 0], sizes[k, 1]
                    )
                    if state == 0:
                        continue
                    seen += 1
                    t = tables[k]
                    count = t[r1 + 1, c1 + 1] - t[r0, c1 + 1] - t[r1 + 1, c0] + t[r0, c0]
                    if count > 0:
                        votes += 1
                    else:
                        misses += 1
                        if misses > missing:
                            break
                ok = seen >= 2 and votes >= 2 and misses <= missing
                misses_out[(i * dims[1] + j) * dims[2] + m] = misses if ok else missing + 1


@kernel
def splat_voxels(
    points: np.ndarray, cams: np.ndarray, sizes: np.ndarray, radius_mm: float, out: np.ndarray
) -> None:
    """Set, in each view's (Hmax, Wmax) uint8 plane of ``out`` (K, Hmax, Wmax), the footprint
    (as :func:`vote_voxels` takes it) of every voxel centre of ``points`` (M, 3) the view sees."""
    for p in range(points.shape[0]):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        for k in range(cams.shape[0]):
            state, r0, r1, c0, c1 = _footprint(
                cams[k], x, y, z, radius_mm, sizes[k, 0], sizes[k, 1]
            )
            if state == 0:
                continue
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    out[k, r, c] = 1
