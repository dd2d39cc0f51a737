"""Numba kernels of the model rasteriser (wrapped by :mod:`humantrack.render.rasterize`).

Camera parameters arrive packed in one float64 array of 22 values:
``fx, fy, cx, cy, skew, k1, k2, p1, p2, k3, R (9, row-major), t (3)``. The kernels trust their
inputs: the wrappers check shapes and dtypes.
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: Points closer to the camera than this (mm) make a part invisible (see the wrapper's notes).
NEAR_MM = 10.0


@nb.njit(cache=True, inline="always")
def _project(cam: np.ndarray, x: float, y: float, z: float, f: float) -> tuple[float, float, float]:
    """Project a world point; returns (u, v, depth) in pixels of the image scaled by 1/f."""
    xc = cam[10] * x + cam[11] * y + cam[12] * z + cam[19]
    yc = cam[13] * x + cam[14] * y + cam[15] * z + cam[20]
    zc = cam[16] * x + cam[17] * y + cam[18] * z + cam[21]
    if zc < NEAR_MM:
        return 0.0, 0.0, zc
    a = xc / zc
    b = yc / zc
    r2 = a * a + b * b
    radial = 1.0 + r2 * (cam[5] + r2 * (cam[6] + r2 * cam[9]))
    ad = a * radial + 2.0 * cam[7] * a * b + cam[8] * (r2 + 2.0 * a * a)
    bd = b * radial + cam[7] * (r2 + 2.0 * b * b) + 2.0 * cam[8] * a * b
    u = cam[0] * ad + cam[4] * bd + cam[2]
    v = cam[1] * bd + cam[3]
    half = 0.5 * (f - 1.0)
    return (u - half) / f, (v - half) / f, zc


@nb.njit(cache=True, inline="always")
def _ring_point(
    ends: np.ndarray, axes: np.ndarray, radii: np.ndarray, ring: np.ndarray, e: int, k: int
) -> tuple[float, float, float]:
    """Point k of end ring e of a cone, in part coordinates (see :func:`_part_hull`)."""
    lx = ends[e, 0] + radii[e, 0] * ring[k, 0] * axes[0, 0] + radii[e, 1] * ring[k, 1] * axes[1, 0]
    ly = ends[e, 1] + radii[e, 0] * ring[k, 0] * axes[0, 1] + radii[e, 1] * ring[k, 1] * axes[1, 1]
    lz = ends[e, 2] + radii[e, 0] * ring[k, 0] * axes[0, 2] + radii[e, 1] * ring[k, 1] * axes[1, 2]
    return lx, ly, lz


@nb.njit(cache=True, inline="always")
def _project_local(
    rot: np.ndarray, org: np.ndarray, cam: np.ndarray, lx: float, ly: float, lz: float, f: float
) -> tuple[float, float, float]:
    """Project a point given in a part's frame (rot (3, 3), org (3,)); as :func:`_project`."""
    wx = org[0] + rot[0, 0] * lx + rot[0, 1] * ly + rot[0, 2] * lz
    wy = org[1] + rot[1, 0] * lx + rot[1, 1] * ly + rot[1, 2] * lz
    wz = org[2] + rot[2, 0] * lx + rot[2, 1] * ly + rot[2, 2] * lz
    return _project(cam, wx, wy, wz, f)


@nb.njit(cache=True)
def _sort_points(pts: np.ndarray, m: int) -> None:
    """Sort the first m points (u, v) of ``pts`` by u, then v: insertion sort, linear time on
    nearly sorted input."""
    for i in range(1, m):
        pu = pts[i, 0]
        pv = pts[i, 1]
        j = i - 1
        while j >= 0 and (pts[j, 0] > pu or (pts[j, 0] == pu and pts[j, 1] > pv)):
            pts[j + 1, 0] = pts[j, 0]
            pts[j + 1, 1] = pts[j, 1]
            j -= 1
        pts[j + 1, 0] = pu
        pts[j + 1, 1] = pv


@nb.njit(cache=True)
def _hull_of_sorted(pts: np.ndarray, m: int, hull: np.ndarray) -> int:
    """Andrew's monotone chain over m points sorted by :func:`_sort_points`.

    Writes the hull into ``hull`` (m + 1, 2) counter-clockwise in (u, v), first vertex repeated
    at the end, and returns the number of distinct vertices (collinear points dropped).
    """
    n = 0
    for i in range(m):
        while (
            n >= 2
            and (
                (hull[n - 1, 0] - hull[n - 2, 0]) * (pts[i, 1] - hull[n - 2, 1])
                - (hull[n - 1, 1] - hull[n - 2, 1]) * (pts[i, 0] - hull[n - 2, 0])
            )
            <= 0.0
        ):
            n -= 1
        hull[n, 0] = pts[i, 0]
        hull[n, 1] = pts[i, 1]
        n += 1
    lower = n + 1
    for i in range(m - 2, -1, -1):
        while (
            n >= lower
            and (
                (hull[n - 1, 0] - hull[n - 2, 0]) * (pts[i, 1] - hull[n - 2, 1])
                - (hull[n - 1, 1] - hull[n - 2, 1]) * (pts[i, 0] - hull[n - 2, 0])
            )
            <= 0.0
        ):
            n -= 1
        hull[n, 0] = pts[i, 0]
        hull[n, 1] = pts[i, 1]
        n += 1
    return n - 1


@nb.njit(cache=True)
def _part_hull(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cam: np.ndarray,
    f: float,
    ring: np.ndarray,
    pts: np.ndarray,
    hull: np.ndarray,
) -> tuple[int, float]:
    """Convex hull of the projected end rings of one cone.

    rot (3, 3), org (3,): part pose; ends (2, 3) proximal/distal and axes (2, 3) u/v in part
    coordinates; radii (2, 2); ring (K, 2) unit-circle samples (already area-corrected);
    pts (2K, 2) and hull (2K + 1, 2) scratch. Returns (number of hull vertices, mean depth);
    0 vertices when any ring point is nearer than NEAR_MM.
    """
    k_ring = ring.shape[0]
    depth_sum = 0.0
    for e in range(2):
        for k in range(k_ring):
            lx, ly, lz = _ring_point(ends, axes, radii, ring, e, k)
            u, v, depth = _project_local(rot, org, cam, lx, ly, lz, f)
            if depth < NEAR_MM:
                return 0, depth
            depth_sum += depth
            i = e * k_ring + k
            pts[i, 0] = u
            pts[i, 1] = v
    m = 2 * k_ring
    _sort_points(pts, m)
    return _hull_of_sorted(pts, m, hull), depth_sum / m


@nb.njit(cache=True)
def _row_span(hull: np.ndarray, n: int, row: float) -> tuple[float, float]:
    """Leftmost and rightmost u where the horizontal line v = row meets the convex polygon."""
    lo = np.inf
    hi = -np.inf
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        v0 = hull[i, 1]
        v1 = hull[j, 1]
        if (v0 <= row <= v1) or (v1 <= row <= v0):
            if v0 == v1:
                u_a = hull[i, 0]
                u_b = hull[j, 0]
            else:
                t = (row - v0) / (v1 - v0)
                u_a = hull[i, 0] + t * (hull[j, 0] - hull[i, 0])
                u_b = u_a
            lo = min(lo, u_a, u_b)
            hi = max(hi, u_a, u_b)
    return lo, hi


@nb.njit(cache=True)
def _fill_hull(hull: np.ndarray, n: int, img: np.ndarray, value: int) -> None:
    """Set every pixel of ``img`` (h, w) whose centre lies in the convex polygon to ``value``."""
    if n < 3:
        return
    h, w = img.shape
    vmin = np.inf
    vmax = -np.inf
    for i in range(n):
        vmin = min(vmin, hull[i, 1])
        vmax = max(vmax, hull[i, 1])
    r0 = max(int(np.ceil(vmin)), 0)
    r1 = min(int(np.floor(vmax)), h - 1)
    for r in range(r0, r1 + 1):
        lo, hi = _row_span(hull, n, float(r))
        if lo > hi:
            continue
        c0 = max(int(np.ceil(lo)), 0)
        c1 = min(int(np.floor(hi)), w - 1)
        for c in range(c0, c1 + 1):
            img[r, c] = value


@nb.njit(cache=True, parallel=True)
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
    """
    n_states, n_parts = rot.shape[0], rot.shape[1]
    m = 2 * ring.shape[0]
    for s in nb.prange(n_states):
        pts = np.empty((m, 2))
        hulls = np.empty((n_parts, m + 1, 2))
        counts = np.zeros(n_parts, dtype=np.int64)
        depths = np.empty(n_parts)
        for p in range(n_parts):
            counts[p], depths[p] = _part_hull(
                rot[s, p], org[s, p], ends[p], axes[p], radii[p], cam, f, ring, pts, hulls[p]
            )
        if labels:
            order = np.argsort(-depths)
            for i in range(n_parts):
                p = order[i]
                _fill_hull(hulls[p], counts[p], out[s], p + 1)
        else:
            for p in range(n_parts):
                _fill_hull(hulls[p], counts[p], out[s], 1)
