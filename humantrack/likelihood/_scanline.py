"""Numba kernels of the scan-line silhouette counts (private: inputs are trusted, see
:func:`humantrack.likelihood.silhouette.pose_overlap_counts` for the checked public wrapper).

The counts ``|M|`` and ``|M and S|`` of a model mask ``M`` against a silhouette ``S`` are found
without drawing ``M``: every part is the convex hull of its projected end rings, built from the
rasteriser's own pieces (:mod:`humantrack.render._kernels`: ring points, projection, sort,
monotone chain), each hull gives one x-span per image row, the spans of all parts in a row are
merged into disjoint intervals, and each interval ``[a, b]`` adds ``b - a + 1`` to ``|M|`` and
``P[r, b + 1] - P[r, a]`` to ``|M and S|``, where ``P`` is the per-row prefix sum of ``S``.

The row spans are those of the rasteriser's ``_fill_hull`` / ``_row_span``, bit for bit: the
same edge interpolation with the same operands, walked edge by edge instead of row by row (each
edge visits only the rows it crosses), so the counts equal those of the drawn masks exactly.
The rings' part-frame points are computed once per call instead of once per state (the same
arithmetic, so the same bits), and each ring is sorted alone before the two are merged.

Where the time goes (``pipelines/benchmark.py``): projecting the 2 x 16 ring points of a part,
sorting them and the monotone chain cost about the same each, and together about three
quarters of a particle's time; the spans and their union the rest, growing with the rows the
body covers. Walking each projected ring (convex in cyclic order) from its leftmost point
instead of sorting it was tried and was slower: both are dominated by mispredicted branches.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack.render._kernels import (
    NEAR_MM,
    _hull_of_sorted,
    _project_local,
    _ring_point,
    _sort_points,
)


@nb.njit(cache=True)
def _hull_spans(
    hull: np.ndarray,
    n: int,
    w: int,
    lo: np.ndarray,
    hi: np.ndarray,
    c0: np.ndarray,
    c1: np.ndarray,
) -> tuple[int, int]:
    """Integer pixel spans of a convex polygon in every image row it covers.

    hull (n + 1, 2) vertices (u, v) from ``_part_hull``; lo, hi (h,) float64 scratch; c0, c1
    (h,) int32, written for the returned rows only. Returns ``(r0, r1)``: rows ``r0..r1``
    (clipped to the image) hold the columns ``c0[r]..c1[r]`` whose pixel centre lies in the
    polygon (empty when ``c0[r] > c1[r]``); ``r0 > r1`` when the polygon is degenerate (n < 3)
    or off the image.
    """
    if n < 3:
        return 0, -1
    vmin = np.inf
    vmax = -np.inf
    for i in range(n):
        vmin = min(vmin, hull[i, 1])
        vmax = max(vmax, hull[i, 1])
    r0 = max(int(np.ceil(vmin)), 0)
    r1 = min(int(np.floor(vmax)), c0.shape[0] - 1)
    if r0 > r1:
        return 0, -1
    lo[r0 : r1 + 1] = np.inf
    hi[r0 : r1 + 1] = -np.inf
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        v0 = hull[i, 1]
        v1 = hull[j, 1]
        ra = max(int(np.ceil(min(v0, v1))), r0)
        rb = min(int(np.floor(max(v0, v1))), r1)
        for r in range(ra, rb + 1):
            # Exactly _row_span's arithmetic for this edge and row.
            row = float(r)
            if v0 == v1:
                u_a = hull[i, 0]
                u_b = hull[j, 0]
            else:
                t = (row - v0) / (v1 - v0)
                u_a = hull[i, 0] + t * (hull[j, 0] - hull[i, 0])
                u_b = u_a
            lo[r] = min(lo[r], u_a, u_b)
            hi[r] = max(hi[r], u_a, u_b)
    for r in range(r0, r1 + 1):
        if lo[r] > hi[r]:
            c0[r] = 1
            c1[r] = 0
        else:
            c0[r] = max(int(np.ceil(lo[r])), 0)
            c1[r] = min(int(np.floor(hi[r])), w - 1)
    return r0, r1


@nb.njit(cache=True)
def _union_counts(
    c0: np.ndarray,
    c1: np.ndarray,
    rows: np.ndarray,
    prefix: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
) -> tuple[int, int]:
    """``|M|`` and ``|M and S|`` of the union of the parts' spans.

    c0, c1 (P, h) int32 spans of each part per row; rows (P, 2) row range of each part (empty
    when ``rows[p, 0] > rows[p, 1]``); prefix (h, w + 1) int32 row prefix sums of S; a, b (P,)
    int64 scratch for one row's spans.
    """
    n_parts = rows.shape[0]
    top = 1 << 30
    bottom = -1
    for p in range(n_parts):
        if rows[p, 0] <= rows[p, 1]:
            top = min(top, rows[p, 0])
            bottom = max(bottom, rows[p, 1])
    area = 0
    inter = 0
    for r in range(top, bottom + 1):
        m = 0
        for p in range(n_parts):
            if rows[p, 0] <= r <= rows[p, 1] and c0[p, r] <= c1[p, r]:
                # Insertion by start column: a row rarely holds more than a few spans.
                lo = c0[p, r]
                hi = c1[p, r]
                j = m - 1
                while j >= 0 and a[j] > lo:
                    a[j + 1] = a[j]
                    b[j + 1] = b[j]
                    j -= 1
                a[j + 1] = lo
                b[j + 1] = hi
                m += 1
        if m == 0:
            continue
        start = a[0]
        stop = b[0]
        for j in range(1, m + 1):
            if j < m and a[j] <= stop + 1:
                stop = max(stop, b[j])
                continue
            area += stop - start + 1
            inter += prefix[r, stop + 1] - prefix[r, start]
            if j < m:
                start = a[j]
                stop = b[j]
    return area, inter


@nb.njit(cache=True)
def _local_rings(
    ends: np.ndarray, axes: np.ndarray, radii: np.ndarray, ring: np.ndarray
) -> np.ndarray:
    """Part-frame ring points of every cone, (P, 2K, 3), point ``e * K + k`` as the rasteriser
    orders them (ends (P, 2, 3), axes (P, 2, 3), radii (P, 2, 2), ring (K, 2))."""
    n_parts, k_ring = ends.shape[0], ring.shape[0]
    out = np.empty((n_parts, 2 * k_ring, 3))
    for p in range(n_parts):
        for e in range(2):
            for k in range(k_ring):
                i = e * k_ring + k
                out[p, i, 0], out[p, i, 1], out[p, i, 2] = _ring_point(
                    ends[p], axes[p], radii[p], ring, e, k
                )
    return out


@nb.njit(cache=True)
def _part_hull_fast(
    rot: np.ndarray,
    org: np.ndarray,
    local: np.ndarray,
    cam: np.ndarray,
    f: float,
    pts: np.ndarray,
    tmp: np.ndarray,
    hull: np.ndarray,
) -> int:
    """The hull of ``_part_hull`` (same vertices, same order) from part-frame points.

    local (2K, 3) from :func:`_local_rings`; pts, tmp (2K, 2) and hull (2K + 1, 2) scratch.
    Returns the number of hull vertices, 0 when a ring point is nearer than NEAR_MM. Each ring
    is sorted on its own and the two merged: the same order as sorting all 2K points at once
    (the sorted order is unique), about 10% faster.
    """
    m = local.shape[0]
    for i in range(m):
        u, v, depth = _project_local(rot, org, cam, local[i, 0], local[i, 1], local[i, 2], f)
        if depth < NEAR_MM:
            return 0
        tmp[i, 0] = u
        tmp[i, 1] = v
    k = m // 2
    _sort_points(tmp[:k], k)
    _sort_points(tmp[k:], m - k)
    a = 0
    b = k
    for t in range(m):
        # Take from the first ring unless the second ring's point sorts strictly before.
        if b >= m or (
            a < k and (tmp[b, 0] > tmp[a, 0] or (tmp[b, 0] == tmp[a, 0] and tmp[b, 1] >= tmp[a, 1]))
        ):
            pts[t, 0] = tmp[a, 0]
            pts[t, 1] = tmp[a, 1]
            a += 1
        else:
            pts[t, 0] = tmp[b, 0]
            pts[t, 1] = tmp[b, 1]
            b += 1
    return _hull_of_sorted(pts, m, hull)


@nb.njit(cache=True, nogil=True)
def _count_range(
    rot: np.ndarray,
    org: np.ndarray,
    local: np.ndarray,
    cam: np.ndarray,
    f: float,
    prefix: np.ndarray,
    start: int,
    stop: int,
    out: np.ndarray,
) -> None:
    """Counts of states ``start..stop - 1`` into ``out`` (see :func:`_scanline_counts`)."""
    n_parts, m = local.shape[0], local.shape[1]
    h = prefix.shape[0]
    w = prefix.shape[1] - 1
    pts = np.empty((m, 2))
    tmp = np.empty((m, 2))
    hull = np.empty((m + 1, 2))
    lo = np.empty(h)
    hi = np.empty(h)
    c0 = np.empty((n_parts, h), dtype=np.int32)
    c1 = np.empty((n_parts, h), dtype=np.int32)
    rows = np.empty((n_parts, 2), dtype=np.int64)
    a = np.empty(n_parts, dtype=np.int64)
    b = np.empty(n_parts, dtype=np.int64)
    for s in range(start, stop):
        for p in range(n_parts):
            nv = _part_hull_fast(rot[s, p], org[s, p], local[p], cam, f, pts, tmp, hull)
            rows[p, 0], rows[p, 1] = _hull_spans(hull, nv, w, lo, hi, c0[p], c1[p])
        out[s, 0], out[s, 1] = _union_counts(c0, c1, rows, prefix, a, b)


@nb.njit(cache=True, parallel=True, nogil=True)
def _scanline_counts(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cam: np.ndarray,
    f: float,
    ring: np.ndarray,
    prefix: np.ndarray,
    n_chunks: int,
    out: np.ndarray,
) -> None:
    """Counts of every state's model mask against one silhouette, without drawing masks.

    rot (N, P, 3, 3), org (N, P, 3); ends (P, 2, 3); axes (P, 2, 3); radii (P, 2, 2); cam (22,)
    packed camera; f the scale; ring (K, 2); prefix (h, w + 1) int32 row prefix sums of S;
    n_chunks >= 1: the states are split into this many chunks, each with its own scratch, run
    in parallel; out (N, 2) int64: ``out[i] = (|M_i|, |M_i and S|)``.
    """
    n_states = rot.shape[0]
    local = _local_rings(ends, axes, radii, ring)
    for chunk in nb.prange(n_chunks):
        first = chunk * n_states // n_chunks
        last = (chunk + 1) * n_states // n_chunks
        _count_range(rot, org, local, cam, f, prefix, first, last, out)


@nb.njit(cache=True, nogil=True)
def _scanline_counts_serial(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cam: np.ndarray,
    f: float,
    ring: np.ndarray,
    prefix: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`_scanline_counts` in the calling thread (for small batches).

    A separate function, not ``njit(_scanline_counts.py_func)``: Numba's cache index does not
    tell a parallel compile from a serial one of the same function.
    """
    local = _local_rings(ends, axes, radii, ring)
    _count_range(rot, org, local, cam, f, prefix, 0, rot.shape[0], out)
