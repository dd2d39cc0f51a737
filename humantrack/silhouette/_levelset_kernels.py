"""Numba kernels of the localized level set (wrapped by :mod:`humantrack.silhouette.levelset`).

All arrays are the region of interest (ROI) of the image, ``(h, w)`` float64 and C-contiguous;
``phi`` is negative inside and a pixel is inside when ``phi <= 0`` (as ``localized_seg.m``).
Window sums arrive as integral images ``(h + 1, w + 1)`` (``cv2.integral`` layout: entry
``[i, j]`` is the sum over rows ``< i`` and columns ``< j``). The kernels trust their inputs:
the wrapper checks shapes and dtypes.

Narrow band (Adalsteinsson and Sethian 1995). After a re-initialisation phi is ``+-far`` except
on the *near* pixels: the front and the pixels within ``window`` rows and columns of it. Row r's
near pixels lie in the columns ``[lo[r], hi[r])`` that :func:`_near_columns` derives from the
front (an empty row has ``lo = w, hi = 0``). The kernels of one iteration only visit those
columns, grown by :func:`_grow`, and give the same values, bit for bit, as visiting every pixel
(tested): band pixels (``|phi| <= band < far``) are near; a pixel becomes a front pixel only if
it or a 4-neighbour is near (two adjacent pixels that are not near were both off the front, so
they are on the same side); a pixel not visited keeps its ``+-far``, which is what a full pass
would give it. :func:`_iterate` grows the columns by 1 for the re-initialisation (every
possible front pixel, and every old near pixel to reset) and by 2 for the step (the pixels the
re-initialisation reads). The kernels run serially: a parallel region per kernel per iteration
cost more than it saved on 2 shared cores.
"""

from __future__ import annotations

import math

import numpy as np

from humantrack._jit import kernel

#: MATLAB's ``eps``, added to the local areas as the reference code does.
EPS = 2.220446049250313e-16
#: Below this squared gradient norm the curvature is taken as zero.
TINY_GRADIENT2 = 1e-12


@kernel(inline="always")
def _box(table: np.ndarray, r0: int, r1: int, c0: int, c1: int) -> float:
    """Sum over rows ``r0 <= r < r1`` and columns ``c0 <= c < c1`` from an integral image."""
    return table[r1, c1] - table[r0, c1] - table[r1, c0] + table[r0, c0]


@kernel(inline="always")
def _region_force(
    a_in: float, s_in: float, s_out: float, a_out: float, i: float, chan_vese: bool
) -> float:
    """The region force at a pixel of feature ``i`` from its window's area and feature sum
    inside (``a_in``, ``s_in``) and outside (``s_out``, ``a_out``) the front: Chan-Vese's
    ``-(u - v)(2 i - u - v)``, or the mean-separation force ``-(u - v)((i - u)/A_in + (i -
    v)/A_out)``, u and v the inside and outside means (areas padded by EPS)."""
    a_in += EPS
    a_out += EPS
    u = s_in / a_in
    v = s_out / a_out
    if chan_vese:
        return -(u - v) * (2.0 * i - u - v)
    return -(u - v) * ((i - u) / a_in + (i - v) / a_out)


@kernel(inline="always")
def _curvature(phi: np.ndarray, r: int, c: int) -> float:
    """kappa = div(grad phi / |grad phi|) from central differences (neighbours clamped)."""
    h, w = phi.shape
    rm = max(r - 1, 0)
    rp = min(r + 1, h - 1)
    cm = max(c - 1, 0)
    cp = min(c + 1, w - 1)
    p = phi[r, c]
    px = 0.5 * (phi[r, cp] - phi[r, cm])
    py = 0.5 * (phi[rp, c] - phi[rm, c])
    pxx = phi[r, cp] - 2.0 * p + phi[r, cm]
    pyy = phi[rp, c] - 2.0 * p + phi[rm, c]
    pxy = 0.25 * (phi[rp, cp] - phi[rp, cm] - phi[rm, cp] + phi[rm, cm])
    g2 = px * px + py * py
    if g2 < TINY_GRADIENT2:
        return 0.0
    return (pxx * py * py - 2.0 * px * py * pxy + pyy * px * px) / (g2 * math.sqrt(g2))


@kernel
def _band_update(
    phi: np.ndarray,
    feature: np.ndarray,
    sum_in: np.ndarray,
    count_in: np.ndarray,
    sum_all: np.ndarray,
    rad: int,
    band: float,
    alpha: float,
    chan_vese: bool,
    active: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    force: np.ndarray,
    curv: np.ndarray,
    band_cols: np.ndarray,
    out: np.ndarray,
) -> float:
    """One gradient-descent step of the localized energy on the narrow band.

    phi, feature (h, w); sum_in, count_in, sum_all (h + 1, w + 1) integral images of
    ``feature * (phi <= 0)``, ``(phi <= 0)`` and ``feature``; active (4,) int64 ``r0, r1, c0,
    c1``: only pixels with ``r0 <= r < r1``, ``c0 <= c < c1`` and ``|phi| <= band`` move.
    lo, hi (h,) int64: row r's columns ``lo[r] <= c < hi[r]`` are visited; every band pixel
    must be among them (pass ``0, w`` for every row to visit all). On the visited pixels,
    writes the image force F and the curvature kappa of band pixels into force and curv (zero
    elsewhere) and ``phi + dt * (F / max|F| + alpha * kappa)`` on the band (phi elsewhere) into
    out; other pixels of the three are not written. band_cols (h, w + 1) int32 is scratch (row
    r's band columns, their count last). Returns dt = 0.45 / (max|dphi| + eps), or 0.0 (and
    out = phi) when dphi is zero on the whole band or the band is empty.
    """
    h, w = phi.shape
    r0, r1, c0, c1 = active[0], active[1], active[2], active[3]
    for r in range(h):
        a, b = lo[r], hi[r]
        for c in range(a, b):
            force[r, c] = 0.0
            curv[r, c] = 0.0
            out[r, c] = phi[r, c]
        n = 0
        if r >= r0 and r < r1:
            top = max(r - rad, 0)
            bottom = min(r + rad + 1, h)
            for c in range(max(a, c0), min(b, c1)):
                if abs(phi[r, c]) > band:
                    continue
                left = max(c - rad, 0)
                right = min(c + rad + 1, w)
                area = float((bottom - top) * (right - left))
                a_in = _box(count_in, top, bottom, left, right)
                s_in = _box(sum_in, top, bottom, left, right)
                s_out = _box(sum_all, top, bottom, left, right) - s_in
                a_out = area - a_in
                f = _region_force(a_in, s_in, s_out, a_out, feature[r, c], chan_vese)
                force[r, c] = f
                curv[r, c] = _curvature(phi, r, c)
                band_cols[r, n] = c
                n += 1
        band_cols[r, w] = n
    f_max = 0.0
    for r in range(r0, r1):
        for k in range(band_cols[r, w]):
            f_max = max(f_max, abs(force[r, band_cols[r, k]]))
    f_scale = 1.0 / f_max if f_max > 0.0 else 0.0
    d_max = 0.0
    for r in range(r0, r1):
        for k in range(band_cols[r, w]):
            c = band_cols[r, k]
            d_max = max(d_max, abs(force[r, c] * f_scale + alpha * curv[r, c]))
    if d_max == 0.0:
        return 0.0
    dt = 0.45 / (d_max + EPS)
    for r in range(r0, r1):
        for k in range(band_cols[r, w]):
            c = band_cols[r, k]
            out[r, c] = phi[r, c] + dt * (force[r, c] * f_scale + alpha * curv[r, c])
    return dt


@kernel
def _interface(
    phi: np.ndarray,
    far: float,
    out: np.ndarray,
    foot: np.ndarray,
    is_front: np.ndarray,
    front_cols: np.ndarray,
    front_count: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> None:
    """Sub-pixel distances and closest points of the pixels next to the zero crossing.

    A pixel p is on the front when one of its 4-neighbours q lies on the other side (``phi <=
    0`` versus ``phi > 0``). Along each axis the slope is the one-sided difference towards a
    crossing neighbour (the steeper of two), else the central difference; with g that slope
    vector, phi is taken linear near p: its distance to the crossing is ``|phi_p| / |g|``
    (exact for a straight front; along one axis it is the interpolated crossing ``phi_p /
    (phi_p - phi_q)``) and its closest point on the crossing is ``p - phi_p g / |g|^2``.

    Visits row r's columns ``lo[r] <= c < hi[r]`` (lo, hi (h,) int64), which must hold every
    front pixel. Front pixels get that distance with their own sign in out, and ``foot[:, r,
    c]`` (foot (4, h, w)) holds the closest point (row, column) and the unit normal ``g / |g|``
    (row, column components); the other visited pixels get ``+-far``. is_front (h, w) uint8
    receives the front flags of the visited pixels and row r's front columns go to
    ``front_cols[r, :front_count[r]]`` in increasing order (front_cols (h, w) int32,
    front_count (h,) int32, written for every row).
    """
    h, w = phi.shape
    for r in range(h):
        n = 0
        rm = max(r - 1, 0)
        rp = min(r + 1, h - 1)
        for c in range(lo[r], hi[r]):
            p = phi[r, c]
            inside = p <= 0.0
            cm = max(c - 1, 0)
            cp = min(c + 1, w - 1)
            gx = 0.0
            gy = 0.0
            cross_x = False
            cross_y = False
            if (phi[r, cm] <= 0.0) != inside:
                gx = p - phi[r, cm]
                cross_x = True
            if (phi[r, cp] <= 0.0) != inside:
                g = phi[r, cp] - p
                if not cross_x or abs(g) > abs(gx):
                    gx = g
                cross_x = True
            if (phi[rm, c] <= 0.0) != inside:
                gy = p - phi[rm, c]
                cross_y = True
            if (phi[rp, c] <= 0.0) != inside:
                g = phi[rp, c] - p
                if not cross_y or abs(g) > abs(gy):
                    gy = g
                cross_y = True
            if not (cross_x or cross_y):
                is_front[r, c] = 0
                out[r, c] = -far if inside else far
                continue
            is_front[r, c] = 1
            front_cols[r, n] = c
            n += 1
            if not cross_x and cp > cm:
                gx = (phi[r, cp] - phi[r, cm]) / (cp - cm)
            if not cross_y and rp > rm:
                gy = (phi[rp, c] - phi[rm, c]) / (rp - rm)
            g = math.sqrt(gx * gx + gy * gy)
            out[r, c] = -abs(p) / g if inside else p / g
            foot[r, n - 1, 0] = r - p * gy / (g * g)
            foot[r, n - 1, 1] = c - p * gx / (g * g)
            foot[r, n - 1, 2] = gy / g
            foot[r, n - 1, 3] = gx / g
        front_count[r] = n


@kernel
def _spread(
    out: np.ndarray,
    foot: np.ndarray,
    is_front: np.ndarray,
    front_cols: np.ndarray,
    front_count: np.ndarray,
    window: int,
) -> None:
    """Distances of the pixels near the front from the front pixels' closest points.

    Every non-front pixel p within ``window`` rows and columns of a front pixel q on its own
    side gets ``min_q sqrt(s^2 + max(t - 1, 0)^2)`` when that is below its current ``|out|``:
    s and t are the normal and tangential offsets of p from q's closest point along q's normal
    (from :func:`_interface`), so p within one pixel along the tangent gets its distance to
    q's tangent line (exact for a straight front; closest points of neighbouring front pixels
    are up to sqrt(2) apart). Front pixels are read, never written.

    The square root is skipped when ``s^2 + max(t - 1, 0)^2`` exceeds ``out^2`` by a relative
    1e-9, far more than the rounding of the squares: then the distance cannot be below
    ``|out|``, and the result is the same as without the test.
    """
    h, w = out.shape
    for r in range(h):
        for rr in range(max(r - window, 0), min(r + window + 1, h)):
            for k in range(front_count[rr]):
                cq = front_cols[rr, k]
                q_inside = out[rr, cq] <= 0.0
                dr = r - foot[rr, k, 0]
                fc = foot[rr, k, 1]
                nr = foot[rr, k, 2]
                nc = foot[rr, k, 3]
                sign = -1.0 if q_inside else 1.0
                for c in range(max(cq - window, 0), min(cq + window + 1, w)):
                    o = out[r, c]
                    dc = c - fc
                    normal = dr * nr + dc * nc
                    tangent = max(abs(dr * nc - dc * nr) - 1.0, 0.0)
                    d = math.sqrt(normal * normal + tangent * tangent)
                    # Branch-free select (same side, not a front pixel, closer).
                    take = (is_front[r, c] == 0) & ((o <= 0.0) == q_inside) & (abs(o) > d)
                    out[r, c] = sign * d if take else o


@kernel
def _near_columns(
    front_cols: np.ndarray, front_count: np.ndarray, window: int, lo: np.ndarray, hi: np.ndarray
) -> None:
    """Row r's near columns ``[lo[r], hi[r])``: within ``window`` rows and columns of the front.

    front_cols (h, w) int32 and front_count (h,) int32 as :func:`_interface` leaves them (each
    row's front columns increasing); lo, hi (h,) int64 receive the bounds, ``w, 0`` for a row
    with no front pixel within ``window`` rows.
    """
    h, w = front_cols.shape
    for r in range(h):
        a = w
        b = 0
        for rr in range(max(r - window, 0), min(r + window + 1, h)):
            n = front_count[rr]
            if n > 0:
                a = min(a, front_cols[rr, 0] - window)
                b = max(b, front_cols[rr, n - 1] + window + 1)
        lo[r] = max(a, 0)
        hi[r] = min(b, w)
        if lo[r] >= hi[r]:
            lo[r] = w
            hi[r] = 0


@kernel
def _grow(lo: np.ndarray, hi: np.ndarray, d: int, w: int, lo_d: np.ndarray, hi_d: np.ndarray):
    """Row column bounds grown by ``d`` rows and columns (the bounds of a dilation by a square).

    lo, hi (h,) int64 as :func:`_near_columns` gives them; lo_d, hi_d (h,) int64 receive row
    r's ``[min lo - d, max hi + d)`` over rows ``r - d .. r + d``, clipped to ``[0, w)`` (``w,
    0`` when all those rows are empty).
    """
    h = lo.shape[0]
    for r in range(h):
        a = w
        b = 0
        for rr in range(max(r - d, 0), min(r + d + 1, h)):
            if lo[rr] < hi[rr]:
                a = min(a, lo[rr])
                b = max(b, hi[rr])
        if a < b:
            lo_d[r] = max(a - d, 0)
            hi_d[r] = min(b + d, w)
        else:
            lo_d[r] = w
            hi_d[r] = 0


class Redistance:
    """Scratch buffers of the re-initialisation for one ROI shape; call as ``f(phi, out)``.

    ``out`` receives the signed distance to the zero crossing of ``phi`` (sign of every pixel
    kept: ``out <= 0`` equals ``phi <= 0``), computed for pixels within ``reach - 1`` rows and
    columns of the front and truncated at ``+-reach``. A pixel at distance d from the front has
    a front pixel on its side whose closest point is within 0.71 px of its own along the front,
    hence within about ``sqrt(d^2 + 0.5)`` px: every pixel closer than ``reach - 0.4`` is found.
    Every pixel is visited; afterwards ``near_columns(lo, hi)`` gives the near columns.
    """

    def __init__(self, shape: tuple[int, int], reach: int) -> None:
        self.reach = int(reach)
        self.window = max(self.reach - 1, 1)
        self.foot = np.empty((*shape, 4))
        self.is_front = np.empty(shape, dtype=np.uint8)
        self.front_cols = np.empty(shape, dtype=np.int32)
        self.front_count = np.empty(shape[0], dtype=np.int32)
        self.all_lo = np.zeros(shape[0], dtype=np.int64)
        self.all_hi = np.full(shape[0], shape[1], dtype=np.int64)

    def __call__(self, phi: np.ndarray, out: np.ndarray) -> None:
        far = float(self.reach)
        fr = (self.foot, self.is_front, self.front_cols, self.front_count)
        _interface(phi, far, out, *fr, self.all_lo, self.all_hi)
        _spread(out, *fr, self.window)

    def near_columns(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Near columns of the last call's result into lo, hi (h,) int64 (see _near_columns)."""
        _near_columns(self.front_cols, self.front_count, self.window, lo, hi)


@kernel
def _integrals(inside: np.ndarray, feature: np.ndarray, count_in: np.ndarray, sum_in: np.ndarray):
    """Integral images of ``inside`` and ``feature * inside`` in ``cv2.integral``'s order.

    inside (h, w) bool, feature (h, w); count_in, sum_in (h + 1, w + 1) receive the tables.
    Each row is a running sum added to the row above (``s += x; S[r + 1, c + 1] = S[r, c + 1]
    + s``), the order of OpenCV's ``integral`` for float64, so the tables equal
    ``cv2.integral(inside.view(np.uint8))`` and ``cv2.integral(np.where(inside, feature,
    0.0))`` bit for bit (tested).
    """
    h, w = inside.shape
    for c in range(w + 1):
        count_in[0, c] = 0.0
        sum_in[0, c] = 0.0
    for r in range(h):
        count_in[r + 1, 0] = 0.0
        sum_in[r + 1, 0] = 0.0
        n = 0.0
        s = 0.0
        for c in range(w):
            if inside[r, c]:
                n += 1.0
                s += feature[r, c]
            else:
                s += 0.0
            count_in[r + 1, c + 1] = count_in[r, c + 1] + n
            sum_in[r + 1, c + 1] = sum_in[r, c + 1] + s


@kernel
def _update_inside(phi: np.ndarray, inside: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Set ``inside = phi <= 0`` (both (h, w)) on row r's columns ``[lo[r], hi[r])``.

    Returns whether any of those pixels changed side.
    """
    h = phi.shape[0]
    changed = False
    for r in range(h):
        for c in range(lo[r], hi[r]):
            now = phi[r, c] <= 0.0
            if now != inside[r, c]:
                inside[r, c] = now
                changed = True
    return changed


@kernel
def _iterate(
    phi: np.ndarray,
    inside: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    feature: np.ndarray,
    sum_all: np.ndarray,
    sum_in: np.ndarray,
    count_in: np.ndarray,
    force: np.ndarray,
    curv: np.ndarray,
    band_cols: np.ndarray,
    stepped: np.ndarray,
    foot: np.ndarray,
    is_front: np.ndarray,
    front_cols: np.ndarray,
    front_count: np.ndarray,
    rad: int,
    band: float,
    alpha: float,
    chan_vese: bool,
    active: np.ndarray,
    far: float,
    window: int,
    iterations: int,
    patience: int,
    still: int,
) -> tuple[int, int]:
    """Up to ``iterations`` level-set iterations in one call: integrals, step, re-initialisation.

    phi (h, w) is the current re-initialised signed distance, inside (h, w) bool its ``phi <=
    0`` and lo, hi (h,) int64 its near columns (:func:`_near_columns`); the three are updated
    in place. One iteration is :func:`_integrals` of inside, :func:`_band_update` into stepped
    on the near columns grown by 2, :func:`_interface` of stepped into phi on those grown by 1,
    :func:`_spread` (window ``window``, truncation ``far``), :func:`_update_inside` and the new
    near columns. ``still`` counts the preceding iterations in which no pixel changed side; the
    loop stops when it reaches ``patience``. The other arrays are scratch (shapes as in those
    kernels; is_front must hold the flags of the last re-initialisation). Returns (iterations
    run, still).
    """
    h, w = phi.shape
    lo1 = np.empty_like(lo)
    hi1 = np.empty_like(hi)
    lo2 = np.empty_like(lo)
    hi2 = np.empty_like(hi)
    done = 0
    for _ in range(iterations):
        _grow(lo, hi, 1, w, lo1, hi1)
        _grow(lo, hi, 2, w, lo2, hi2)
        _integrals(inside, feature, count_in, sum_in)
        _band_update(
            phi, feature, sum_in, count_in, sum_all, rad, band, alpha, chan_vese, active,
            lo2, hi2, force, curv, band_cols, stepped,
        )  # fmt: skip
        _interface(stepped, far, phi, foot, is_front, front_cols, front_count, lo1, hi1)
        _spread(phi, foot, is_front, front_cols, front_count, window)
        changed = _update_inside(phi, inside, lo1, hi1)
        _near_columns(front_cols, front_count, window, lo, hi)
        done += 1
        still = 0 if changed else still + 1
        if still >= patience:
            break
    return done, still
