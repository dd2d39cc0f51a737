"""Pixel-list kernels of the localized level set: the same iteration as
:func:`humantrack.silhouette._levelset_kernels._iterate`, bit for bit, at the cost of the front.

The row-span kernels visit every pixel between a row's first and last near pixel (the inside of
a person's torso included) and rebuild both integral images of the region of interest every
iteration. These kernels keep explicit lists instead, in the arrays of a ``SparseState``
(:mod:`~humantrack.silhouette._levelset_sparse_state`):

* the *front* (pixels with a 4-neighbour on the other side), its closest points and normals;
* the *near* pixels (front, and every pixel the spreading gave a distance below ``far``): every
  other pixel of the ROI holds exactly ``+-far``;
* the *band* (near pixels of the active box with ``|phi| <= band``).

One iteration: the step on the band (the force and curvature of
:func:`~humantrack.silhouette._levelset_kernels._band_update`, same expressions), the list C of
band pixels that changed side, then the re-initialisation of
:func:`~humantrack.silhouette._levelset_kernels._interface` and ``_spread``, visiting only what can
change. A pixel is on the new front only if it was on the old one or it or a 4-neighbour is in
C (two 4-neighbours that both kept their side were on the front already when their sides
differ), so the front test runs on those candidates alone; the old near pixels are reset to
``+-far`` and the spreading runs from the new front, as the row-span kernel does. The sides
only change on C (the re-initialisation keeps every pixel's side), so ``inside`` is flipped
there.

Window sums. With ``incremental`` the window sums of ``H(-phi)`` and ``I H(-phi)`` at every ROI
pixel are kept in two tables and updated for each pixel of C (its ``(2 rad + 1)^2`` window),
instead of rebuilding the integral images: 10-30 pixels change side per iteration on the
studio clips, against 31,000 pixels per integral image. Sums of integers below 2^53 are exact
in any order, so for an integer-valued feature (the grey levels of an 8-bit frame) both give the
same numbers, bit for bit; ``_levelset_sparse_state.integer_valued`` decides. Otherwise the
integral images are rebuilt every iteration as before (``incremental`` False).

Sums and maxima are order-independent (maxima exactly; the window sums as above), so visiting
list order instead of row order changes no value: the masks and phi equal the row-span
kernels' bit for bit (tested, also through their ``py_func``).
"""

from __future__ import annotations

import math

import numpy as np

from humantrack._jit import kernel
from humantrack.silhouette._levelset_kernels import (
    EPS,
    _box,
    _curvature,
    _integrals,
    _region_force,
)

#: Index of each count in ``SparseState.counts``.
N_FRONT, N_NEAR, N_BAND, STAMP = 0, 1, 2, 3
#: Codes of ``SparseState.side``: a front pixel, and the other pixels inside and outside.
FRONT, INSIDE, OUTSIDE = np.uint8(0), np.uint8(1), np.uint8(2)


@kernel(inline="always")
def _band_list(
    phi: np.ndarray, near: np.ndarray, n_near: int, band: float, active: np.ndarray, out
) -> int:
    """Near pixels inside the active box with ``|phi| <= band`` into out; returns their count."""
    r0, r1, c0, c1 = active[0], active[1], active[2], active[3]
    n = 0
    for k in range(n_near):
        r = near[k, 0]
        c = near[k, 1]
        if r >= r0 and r < r1 and c >= c0 and c < c1 and abs(phi[r, c]) <= band:
            out[n, 0] = r
            out[n, 1] = c
            n += 1
    return n


@kernel(inline="always")
def _front_point(stepped: np.ndarray, r: int, c: int, far: float, foot: np.ndarray, k: int):
    """The front test and sub-pixel distance of :func:`_interface` at (r, c), same arithmetic.

    Returns (is front, value): for a front pixel its signed distance, with its closest point and
    normal written to foot[k]; else ``+-far``.
    """
    h, w = stepped.shape
    rm = max(r - 1, 0)
    rp = min(r + 1, h - 1)
    cm = max(c - 1, 0)
    cp = min(c + 1, w - 1)
    p = stepped[r, c]
    inside = p <= 0.0
    left = stepped[r, cm]
    right = stepped[r, cp]
    up = stepped[rm, c]
    down = stepped[rp, c]
    # The crossings and slopes of _interface, written as selects (no data-dependent jumps).
    cross_l = (left <= 0.0) != inside
    cross_r = (right <= 0.0) != inside
    cross_u = (up <= 0.0) != inside
    cross_d = (down <= 0.0) != inside
    if not (cross_l | cross_r | cross_u | cross_d):
        return False, (-far if inside else far)
    g_l = p - left
    g_r = right - p
    g_u = p - up
    g_d = down - p
    central_x = (right - left) / (cp - cm) if cp > cm else 0.0
    central_y = (down - up) / (rp - rm) if rp > rm else 0.0
    steeper_x = g_r if abs(g_r) > abs(g_l) else g_l
    steeper_y = g_d if abs(g_d) > abs(g_u) else g_u
    gx = (steeper_x if cross_r else g_l) if cross_l else (g_r if cross_r else central_x)
    gy = (steeper_y if cross_d else g_u) if cross_u else (g_d if cross_d else central_y)
    g = math.sqrt(gx * gx + gy * gy)
    foot[k, 0] = r - p * gy / (g * g)
    foot[k, 1] = c - p * gx / (g * g)
    foot[k, 2] = gy / g
    foot[k, 3] = gx / g
    return True, (-abs(p) / g if inside else p / g)


@kernel(inline="always")
def _spread_square(phi, side, dist2, foot, k, rq, cq, r_lo, r_hi, c_lo, c_hi) -> None:
    """Lower ``dist2`` (h, w) over rows ``r_lo:r_hi`` and columns ``c_lo:c_hi`` to the squared
    distance of :func:`_spread` from front pixel k at (rq, cq) (closest point and normal in
    ``foot[k]``), on the pixels of its side (side (h, w) uint8, :data:`FRONT` excluded)."""
    q_side = INSIDE if phi[rq, cq] <= 0.0 else OUTSIDE
    fr = foot[k, 0]
    fc = foot[k, 1]
    nr = foot[k, 2]
    nc = foot[k, 3]
    for r in range(r_lo, r_hi):
        dr = r - fr
        for c in range(c_lo, c_hi):
            dc = c - fc
            normal = dr * nr + dc * nc
            tangent = max(abs(dr * nc - dc * nr) - 1.0, 0.0)
            d2 = normal * normal + tangent * tangent
            # Branch-free: a min with inf on the pixels of the other side and the front.
            dist2[r, c] = min(dist2[r, c], d2 if side[r, c] == q_side else math.inf)


@kernel(inline="always")
def _take_roots(phi, stepped, dist2, far, near, n, r_lo, r_hi, c_lo, c_hi) -> int:
    """Over rows ``r_lo:r_hi`` and columns ``c_lo:c_hi``: where ``dist2`` is finite, reset it
    to inf and, when its root d is below far, set phi and stepped to ``+-d`` (phi's sign kept)
    and append the pixel to near (m, 2) after its first n rows. Returns the new count."""
    for r in range(r_lo, r_hi):
        for c in range(c_lo, c_hi):
            d2 = dist2[r, c]
            if d2 < math.inf:
                dist2[r, c] = math.inf
                d = math.sqrt(d2)
                if d < far:
                    v = -d if phi[r, c] <= 0.0 else d
                    phi[r, c] = v
                    stepped[r, c] = v
                    near[n, 0] = r
                    near[n, 1] = c
                    n += 1
    return n


@kernel(inline="always")
def _redistance(
    stepped,
    phi,
    side,
    dist2,
    cand,
    n_cand,
    near,
    n_near,
    front,
    foot,
    new_foot,
    new_near,
    front_value,
    far,
    window,
) -> tuple[int, int]:
    """The re-initialisation of ``Redistance`` (``_interface`` then ``_spread``) of stepped,
    into phi and stepped both.

    The candidates ``cand[:n_cand]`` (every pixel that can be on the front of stepped) get the
    front test and distance of ``_interface``; the front's pixels, closest points and normals
    go to ``front`` and ``foot`` (side := FRONT; the other candidates' side must already be
    stepped's; front_value (n,) is scratch); the old near pixels ``near[:n_near]`` are reset
    to ``+-far`` (stepped's sign); the spreading of ``_spread`` gives the other pixels their
    distance. Pixels outside the old near ones, the front and the spreading's reach are not
    written (they must hold ``+-far`` in both). Writes the front then the pixels the spreading
    reached into new_near. Returns (front count, new near count).
    """
    h, w = phi.shape
    m = 0
    for k in range(n_cand):
        r = cand[k, 0]
        c = cand[k, 1]
        on, value = _front_point(stepped, r, c, far, new_foot, m)
        if on:
            side[r, c] = FRONT
            front[m, 0] = r
            front[m, 1] = c
            front_value[m] = value
            m += 1
    n_front = m
    # Only now (the front tests read stepped): the old near pixels to +-far, then the front.
    for k in range(n_near):
        r = near[k, 0]
        c = near[k, 1]
        v = -far if stepped[r, c] <= 0.0 else far
        phi[r, c] = v
        stepped[r, c] = v
    for k in range(n_front):
        r = front[k, 0]
        c = front[k, 1]
        phi[r, c] = front_value[k]
        stepped[r, c] = front_value[k]
        new_near[k, 0] = r
        new_near[k, 1] = c
        for j in range(4):
            foot[k, j] = new_foot[k, j]
    # Spread from the new front (as _spread): the least squared distance first, its root
    # last (the root of the least square is the least root, sqrt being monotone and
    # correctly rounded, so the values equal _spread's).
    for k in range(n_front):
        rq = front[k, 0]
        cq = front[k, 1]
        if window == 2 and rq >= 2 and rq + 2 < h and cq >= 2 and cq + 2 < w:
            # The usual case (default band), with a trip count the compiler sees.
            _spread_square(phi, side, dist2, foot, k, rq, cq, rq - 2, rq + 3, cq - 2, cq + 3)
        else:
            _spread_square(
                phi, side, dist2, foot, k, rq, cq, max(rq - window, 0),
                min(rq + window + 1, h), max(cq - window, 0), min(cq + window + 1, w),
            )  # fmt: skip
    n_new = n_front
    for k in range(n_front):
        rq = front[k, 0]
        cq = front[k, 1]
        if window == 2 and rq >= 2 and rq + 2 < h and cq >= 2 and cq + 2 < w:
            n_new = _take_roots(
                phi, stepped, dist2, far, new_near, n_new, rq - 2, rq + 3, cq - 2, cq + 3
            )
        else:
            n_new = _take_roots(
                phi, stepped, dist2, far, new_near, n_new, max(rq - window, 0),
                min(rq + window + 1, h), max(cq - window, 0), min(cq + window + 1, w),
            )  # fmt: skip
    return n_front, n_new


@kernel
def _sparse_iterate(
    phi: np.ndarray,
    stepped: np.ndarray,
    inside: np.ndarray,
    feature: np.ndarray,
    sum_all: np.ndarray,
    sum_in: np.ndarray,
    count_in: np.ndarray,
    win_count: np.ndarray,
    win_sum: np.ndarray,
    win_all: np.ndarray,
    win_area: np.ndarray,
    side: np.ndarray,
    mark: np.ndarray,
    dist2: np.ndarray,
    front: np.ndarray,
    foot: np.ndarray,
    near: np.ndarray,
    band_px: np.ndarray,
    lists: np.ndarray,
    new_foot: np.ndarray,
    values: np.ndarray,
    counts: np.ndarray,
    rad: int,
    band: float,
    alpha: float,
    chan_vese: bool,
    active: np.ndarray,
    far: float,
    window: int,
    incremental: bool,
    iterations: int,
    patience: int,
    still: int,
) -> tuple[int, int]:
    """Up to ``iterations`` iterations of the row-span ``_iterate``, on pixel lists.

    phi, stepped (h, w) float64, equal on entry and exit; inside (h, w) bool; feature (h, w);
    sum_all (h + 1, w + 1) integral image of the feature; sum_in, count_in (h + 1, w + 1)
    scratch for the integral images (``incremental`` False); win_count, win_sum, win_all,
    win_area (h, w) the window sums of ``H(-phi)``, ``I H(-phi)`` (both updated in place) and
    ``I`` and the window areas, valid on the active box (``incremental`` True, else unread;
    ``_window_tables``); side (h, w) uint8 :data:`FRONT`, :data:`INSIDE` or :data:`OUTSIDE`;
    mark (h, w) int32 visit stamps (compared with counts[STAMP]); dist2 (h, w) float64
    scratch, inf on entry and exit; front, near, band_px (n, 2) int32 and foot (n, 4) the
    lists of the current phi, their lengths in counts (4,) int64 (:data:`N_FRONT`,
    :data:`N_NEAR`, :data:`N_BAND`); lists (3, n, 2) int32, new_foot (n, 4) and values (2, n)
    scratch; n = h w. The settings as ``_iterate``'s. Returns (iterations run, still).
    """
    h, w = phi.shape
    r0, r1, c0, c1 = active[0], active[1], active[2], active[3]
    done = 0
    for _ in range(iterations):
        n_front = counts[N_FRONT]
        n_near = counts[N_NEAR]
        n_band = counts[N_BAND]
        if not incremental:
            _integrals(inside, feature, count_in, sum_in)
        # Step on the band (as _band_update).
        f_max = 0.0
        for k in range(n_band):
            r = band_px[k, 0]
            c = band_px[k, 1]
            if incremental:
                a_in = win_count[r, c]
                s_in = win_sum[r, c]
                s_out = win_all[r, c] - s_in
                a_out = win_area[r, c] - a_in
            else:
                top = max(r - rad, 0)
                bottom = min(r + rad + 1, h)
                left = max(c - rad, 0)
                right = min(c + rad + 1, w)
                a_in = _box(count_in, top, bottom, left, right)
                s_in = _box(sum_in, top, bottom, left, right)
                s_out = _box(sum_all, top, bottom, left, right) - s_in
                a_out = float((bottom - top) * (right - left)) - a_in
            f = _region_force(a_in, s_in, s_out, a_out, feature[r, c], chan_vese)
            values[0, k] = f
            values[1, k] = _curvature(phi, r, c)
            f_max = max(f_max, abs(f))
        f_scale = 1.0 / f_max if f_max > 0.0 else 0.0
        d_max = 0.0
        for k in range(n_band):
            d_max = max(d_max, abs(values[0, k] * f_scale + alpha * values[1, k]))
        changed = lists[0]
        n_changed = 0
        if d_max > 0.0:
            dt = 0.45 / (d_max + EPS)
            for k in range(n_band):
                r = band_px[k, 0]
                c = band_px[k, 1]
                p = phi[r, c]
                q = p + dt * (values[0, k] * f_scale + alpha * values[1, k])
                stepped[r, c] = q
                if (q <= 0.0) != (p <= 0.0):
                    changed[n_changed, 0] = r
                    changed[n_changed, 1] = c
                    n_changed += 1
        # Front candidates: the old front, C and C's 4-neighbours (each once).
        counts[STAMP] += 1
        stamp = counts[STAMP]
        cand = lists[1]
        n_cand = 0
        for k in range(n_front):
            r = front[k, 0]
            c = front[k, 1]
            mark[r, c] = stamp
            cand[n_cand, 0] = r
            cand[n_cand, 1] = c
            n_cand += 1
            side[r, c] = INSIDE if stepped[r, c] <= 0.0 else OUTSIDE
        for k in range(n_changed):
            r = changed[k, 0]
            c = changed[k, 1]
            side[r, c] = INSIDE if stepped[r, c] <= 0.0 else OUTSIDE
            for j in range(5):
                rr = r + (j == 1) - (j == 2)
                cc = c + (j == 3) - (j == 4)
                if rr >= 0 and rr < h and cc >= 0 and cc < w and mark[rr, cc] != stamp:
                    mark[rr, cc] = stamp
                    cand[n_cand, 0] = rr
                    cand[n_cand, 1] = cc
                    n_cand += 1
        new_near = lists[2]
        n_front, n_new = _redistance(
            stepped, phi, side, dist2, cand, n_cand, near, n_near, front, foot, new_foot,
            new_near, values[0], far, window,
        )  # fmt: skip
        # Sides flip on C only; window sums follow.
        for k in range(n_changed):
            r = changed[k, 0]
            c = changed[k, 1]
            now = stepped[r, c] <= 0.0
            inside[r, c] = now
            if incremental:
                sgn = 1.0 if now else -1.0
                x = sgn * feature[r, c]
                for rr in range(max(r - rad, r0), min(r + rad + 1, r1)):
                    for cc in range(max(c - rad, c0), min(c + rad + 1, c1)):
                        win_count[rr, cc] += sgn
                        win_sum[rr, cc] += x
        # The new near pixels and band (as _band_list); stepped = phi again.
        n_band = 0
        for k in range(n_new):
            r = new_near[k, 0]
            c = new_near[k, 1]
            p = phi[r, c]
            near[k, 0] = r
            near[k, 1] = c
            # The new band (as _band_list).
            if r >= r0 and r < r1 and c >= c0 and c < c1 and abs(p) <= band:
                band_px[n_band, 0] = r
                band_px[n_band, 1] = c
                n_band += 1
        counts[N_FRONT] = n_front
        counts[N_NEAR] = n_new
        counts[N_BAND] = n_band
        done += 1
        still = 0 if n_changed > 0 else still + 1
        if still >= patience:
            break
    return done, still
