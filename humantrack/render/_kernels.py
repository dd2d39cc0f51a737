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
def _pixel(cam: np.ndarray, xc: float, yc: float, zc: float, f: float) -> tuple[float, float]:
    """Lens distortion and intrinsics of a camera-frame point (zc > 0): pixel (u, v) of the image
    scaled by 1/f."""
    a = xc / zc
    b = yc / zc
    r2 = a * a + b * b
    radial = 1.0 + r2 * (cam[5] + r2 * (cam[6] + r2 * cam[9]))
    ad = a * radial + 2.0 * cam[7] * a * b + cam[8] * (r2 + 2.0 * a * a)
    bd = b * radial + cam[7] * (r2 + 2.0 * b * b) + 2.0 * cam[8] * a * b
    u = cam[0] * ad + cam[4] * bd + cam[2]
    v = cam[1] * bd + cam[3]
    half = 0.5 * (f - 1.0)
    return (u - half) / f, (v - half) / f


@nb.njit(cache=True, inline="always")
def _project(cam: np.ndarray, x: float, y: float, z: float, f: float) -> tuple[float, float, float]:
    """Project a world point; returns (u, v, depth) in pixels of the image scaled by 1/f."""
    xc = cam[10] * x + cam[11] * y + cam[12] * z + cam[19]
    yc = cam[13] * x + cam[14] * y + cam[15] * z + cam[20]
    zc = cam[16] * x + cam[17] * y + cam[18] * z + cam[21]
    if zc < NEAR_MM:
        return 0.0, 0.0, zc
    u, v = _pixel(cam, xc, yc, zc, f)
    return u, v, zc


@nb.njit(cache=True, inline="always")
def _compose(rot: np.ndarray, org: np.ndarray, cam: np.ndarray, out: np.ndarray) -> None:
    """Camera-from-part transform of one part pose: ``out[:9]`` the rotation ``R_cam @ rot``
    (row-major), ``out[9:]`` the translation ``R_cam @ org + t_cam`` (out (12,) float64).

    Composing once per part and view, then mapping each ring point with :func:`_to_camera`,
    takes half the multiplications of taking every point to the world first.
    """
    for i in range(3):
        r0 = cam[10 + 3 * i]
        r1 = cam[11 + 3 * i]
        r2 = cam[12 + 3 * i]
        for j in range(3):
            out[3 * i + j] = r0 * rot[0, j] + r1 * rot[1, j] + r2 * rot[2, j]
        out[9 + i] = r0 * org[0] + r1 * org[1] + r2 * org[2] + cam[19 + i]


@nb.njit(cache=True, inline="always")
def _to_camera(mt: np.ndarray, lx: float, ly: float, lz: float) -> tuple[float, float, float]:
    """A part-frame point in the camera frame, by the transform of :func:`_compose`."""
    xc = mt[0] * lx + mt[1] * ly + mt[2] * lz + mt[9]
    yc = mt[3] * lx + mt[4] * ly + mt[5] * lz + mt[10]
    zc = mt[6] * lx + mt[7] * ly + mt[8] * lz + mt[11]
    return xc, yc, zc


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
    mt = np.empty(12)
    _compose(rot, org, cam, mt)
    for e in range(2):
        for k in range(k_ring):
            lx, ly, lz = _ring_point(ends, axes, radii, ring, e, k)
            xc, yc, depth = _to_camera(mt, lx, ly, lz)
            if depth < NEAR_MM:
                return 0, depth
            depth_sum += depth
            i = e * k_ring + k
            pts[i, 0], pts[i, 1] = _pixel(cam, xc, yc, depth, f)
    m = 2 * k_ring
    _sort_points(pts, m)
    return _hull_of_sorted(pts, m, hull), depth_sum / m


@nb.njit(cache=True, error_model="numpy")
def _polygon_spans(
    hull: np.ndarray, n: int, h: int, w: int, c0: np.ndarray, c1: np.ndarray
) -> tuple[int, int]:
    """Pixel spans of a convex polygon in every image row it covers.

    hull (n + 1, 2) vertices (u, v) in order (either orientation, as
    :func:`_hull_of_sorted` writes them); h, w the image size; c0, c1 (>= h,) int32, written
    for the returned rows only. Returns ``(r0, r1)``: row r in ``r0..r1`` (clipped to the
    image) holds the columns ``c0[r]..c1[r]`` whose pixel centre lies in the closed polygon
    (none when ``c0[r] > c1[r]``); ``r0 > r1`` when the polygon is degenerate (n < 3) or off
    the image.

    From the topmost vertex the boundary runs down to the bottom on both sides; the two chains
    are walked together, one edge of each per row, so the work is linear in rows plus vertices.
    """
    if n < 3:
        return 0, -1
    top = 0
    vmax = hull[0, 1]
    for i in range(1, n):
        if hull[i, 1] < hull[top, 1]:
            top = i
        vmax = max(vmax, hull[i, 1])
    # Clamped before the conversion, so far-off vertices cannot overflow an int.
    r0 = max(int(np.ceil(max(hull[top, 1], -1.0))), 0)
    r1 = min(int(np.floor(min(vmax, float(h)))), h - 1)
    if r0 > r1:
        return 0, -1
    a = top
    an = top + 1 if top + 1 < n else 0
    b = top
    bn = top - 1 if top > 0 else n - 1
    for r in range(r0, r1 + 1):
        row = float(r)
        while hull[an, 1] < row:
            a = an
            an = a + 1 if a + 1 < n else 0
        while hull[bn, 1] < row:
            b = bn
            bn = b - 1 if b > 0 else n - 1
        # Edge a -> an and edge b -> bn both have v[start] <= row <= v[end].
        va, van = hull[a, 1], hull[an, 1]
        if va == van:
            lo = min(hull[a, 0], hull[an, 0])
            hi = max(hull[a, 0], hull[an, 0])
        else:
            ua = hull[a, 0] + (row - va) / (van - va) * (hull[an, 0] - hull[a, 0])
            lo = ua
            hi = ua
        vb, vbn = hull[b, 1], hull[bn, 1]
        if vb == vbn:
            lo = min(lo, hull[b, 0], hull[bn, 0])
            hi = max(hi, hull[b, 0], hull[bn, 0])
        else:
            ub = hull[b, 0] + (row - vb) / (vbn - vb) * (hull[bn, 0] - hull[b, 0])
            lo = min(lo, ub)
            hi = max(hi, ub)
        c0[r] = max(int(np.ceil(max(lo, -1.0))), 0)
        c1[r] = min(int(np.floor(min(hi, float(w)))), w - 1)
    return r0, r1


@nb.njit(cache=True)
def _fill_hull(
    hull: np.ndarray, n: int, img: np.ndarray, value: int, c0: np.ndarray, c1: np.ndarray
) -> None:
    """Set every pixel of ``img`` (h, w) whose centre lies in the convex polygon to ``value``
    (c0, c1 (h,) int32 scratch for :func:`_polygon_spans`)."""
    h, w = img.shape
    r0, r1 = _polygon_spans(hull, n, h, w, c0, c1)
    for r in range(r0, r1 + 1):
        for c in range(c0[r], c1[r] + 1):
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
    h = out.shape[1]
    for s in nb.prange(n_states):
        c0 = np.empty(h, dtype=np.int32)
        c1 = np.empty(h, dtype=np.int32)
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
                _fill_hull(hulls[p], counts[p], out[s], p + 1, c0, c1)
        else:
            for p in range(n_parts):
                _fill_hull(hulls[p], counts[p], out[s], 1, c0, c1)
