"""Numba kernels of the model rasteriser (wrapped by :mod:`humantrack.render.rasterize`).

Camera parameters arrive packed in one float64 array of 22 values:
``fx, fy, cx, cy, skew, k1, k2, p1, p2, k3, R (9, row-major), t (3)``. The kernels trust their
inputs: the wrappers check shapes and dtypes.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel

#: Points closer to the camera than this (mm) make a part invisible (see the wrapper's notes).
NEAR_MM = 10.0


@kernel(inline="always")
def _distort(
    a: float, b: float, k1: float, k2: float, k3: float, p1: float, p2: float
) -> tuple[float, float]:
    """Brown-Conrady lens distortion of normalised image coordinates (a, b) = (x/z, y/z):
    radial k1, k2, k3 and tangential p1, p2 (the camera module's model)."""
    r2 = a * a + b * b
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    ad = a * radial + 2.0 * p1 * a * b + p2 * (r2 + 2.0 * a * a)
    bd = b * radial + p1 * (r2 + 2.0 * b * b) + 2.0 * p2 * a * b
    return ad, bd


@kernel(inline="always")
def _intrinsics(
    ad: float, bd: float, fx: float, fy: float, cx: float, cy: float, skew: float, f: float
) -> tuple[float, float]:
    """Pixel (u, v) of the image scaled by 1/f from distorted normalised coordinates (ad, bd)."""
    half = 0.5 * (f - 1.0)
    inv = 1.0 / f  # exact for the scales 1, 2 and 4, so the same as dividing by f
    return (fx * ad + skew * bd + cx - half) * inv, (fy * bd + cy - half) * inv


@kernel(inline="always")
def _pixel(cam: np.ndarray, xc: float, yc: float, zc: float, f: float) -> tuple[float, float]:
    """Lens distortion and intrinsics of a camera-frame point (zc > 0): pixel (u, v) of the image
    scaled by 1/f."""
    ad, bd = _distort(xc / zc, yc / zc, cam[5], cam[6], cam[9], cam[7], cam[8])
    return _intrinsics(ad, bd, cam[0], cam[1], cam[2], cam[3], cam[4], f)


@kernel(inline="always")
def _project(cam: np.ndarray, x: float, y: float, z: float, f: float) -> tuple[float, float, float]:
    """Project a world point; returns (u, v, depth) in pixels of the image scaled by 1/f."""
    xc = cam[10] * x + cam[11] * y + cam[12] * z + cam[19]
    yc = cam[13] * x + cam[14] * y + cam[15] * z + cam[20]
    zc = cam[16] * x + cam[17] * y + cam[18] * z + cam[21]
    if zc < NEAR_MM:
        return 0.0, 0.0, zc
    u, v = _pixel(cam, xc, yc, zc, f)
    return u, v, zc


@kernel(inline="always")
def _compose(rot: np.ndarray, org: np.ndarray, cam: np.ndarray, out: np.ndarray) -> None:
    """Camera-from-part transform of one part pose: ``out[:9]`` the rotation ``R_cam @ rot``
    (row-major), ``out[9:]`` the translation ``R_cam @ org + t_cam`` (out (12,) float64).

    Composing once per part and view, then mapping each ring point with it
    (:func:`_project_rings`), takes half the multiplications of taking every point to the world
    first.
    """
    for i in range(3):
        r0 = cam[10 + 3 * i]
        r1 = cam[11 + 3 * i]
        r2 = cam[12 + 3 * i]
        for j in range(3):
            out[3 * i + j] = r0 * rot[0, j] + r1 * rot[1, j] + r2 * rot[2, j]
        out[9 + i] = r0 * org[0] + r1 * org[1] + r2 * org[2] + cam[19 + i]


@kernel(inline="always")
def _project_local(
    rot: np.ndarray, org: np.ndarray, cam: np.ndarray, lx: float, ly: float, lz: float, f: float
) -> tuple[float, float, float]:
    """Project a point given in a part's frame (rot (3, 3), org (3,)); as :func:`_project`."""
    wx = org[0] + rot[0, 0] * lx + rot[0, 1] * ly + rot[0, 2] * lz
    wy = org[1] + rot[1, 0] * lx + rot[1, 1] * ly + rot[1, 2] * lz
    wz = org[2] + rot[2, 0] * lx + rot[2, 1] * ly + rot[2, 2] * lz
    return _project(cam, wx, wy, wz, f)


@kernel(inline="always")
def _ring_point(
    ends: np.ndarray, axes: np.ndarray, radii: np.ndarray, ring: np.ndarray, e: int, k: int
) -> tuple[float, float, float]:
    """Point k of end ring e of a cone, in part coordinates (see :func:`_local_rings`)."""
    lx = ends[e, 0] + radii[e, 0] * ring[k, 0] * axes[0, 0] + radii[e, 1] * ring[k, 1] * axes[1, 0]
    ly = ends[e, 1] + radii[e, 0] * ring[k, 0] * axes[0, 1] + radii[e, 1] * ring[k, 1] * axes[1, 1]
    lz = ends[e, 2] + radii[e, 0] * ring[k, 0] * axes[0, 2] + radii[e, 1] * ring[k, 1] * axes[1, 2]
    return lx, ly, lz


@kernel
def _local_rings(
    ends: np.ndarray, axes: np.ndarray, radii: np.ndarray, ring: np.ndarray
) -> np.ndarray:
    """Part-frame ring points of every cone, (P, 3, 2K) (coordinates first, so the projection
    loop reads them contiguously): point ``e * K + k`` is sample k of end ring e (ends
    (P, 2, 3), axes (P, 2, 3), radii (P, 2, 2), ring (K, 2))."""
    n_parts, k_ring = ends.shape[0], ring.shape[0]
    out = np.empty((n_parts, 3, 2 * k_ring))
    for p in range(n_parts):
        for e in range(2):
            for k in range(k_ring):
                i = e * k_ring + k
                out[p, 0, i], out[p, 1, i], out[p, 2, i] = _ring_point(
                    ends[p], axes[p], radii[p], ring, e, k
                )
    return out


@kernel(error_model="numpy", inline="always")
def _project_rings(
    mt: np.ndarray, local: np.ndarray, cam: np.ndarray, f: float, pts: np.ndarray
) -> tuple[float, float, float]:
    """Project one cone's ring points (local (3, 2K), part frame) by the camera-from-part
    transform mt (:func:`_compose`) into pts (3, 2K): pixel u and v at 1/f, and the depth.

    Returns ``(nearest depth, v_min, v_max)``; when the nearest is below NEAR_MM, u and v are
    not meaningful (and v_min > v_max is returned). The transform and the camera's parameters
    are read into locals first and the points go through one branch-free loop (:func:`_pixel`'s
    :func:`_distort` and :func:`_intrinsics`, so the same pixels to the bit): with nothing to reload
    after each store, the compiler vectorises it (0.3 us less per view-evaluation at 1/2 than
    reading the camera's array in the loop).
    """
    m = local.shape[1]
    m0, m1, m2, m3, m4, m5 = mt[0], mt[1], mt[2], mt[3], mt[4], mt[5]
    m6, m7, m8, m9, m10, m11 = mt[6], mt[7], mt[8], mt[9], mt[10], mt[11]
    fx, fy, cx, cy, skew = cam[0], cam[1], cam[2], cam[3], cam[4]
    k1, k2, p1, p2, k3 = cam[5], cam[6], cam[7], cam[8], cam[9]
    for i in range(m):
        lx, ly, lz = local[0, i], local[1, i], local[2, i]
        zc = m6 * lx + m7 * ly + m8 * lz + m11
        ad, bd = _distort(
            (m0 * lx + m1 * ly + m2 * lz + m9) / zc,
            (m3 * lx + m4 * ly + m5 * lz + m10) / zc,
            k1,
            k2,
            k3,
            p1,
            p2,
        )
        pts[0, i], pts[1, i] = _intrinsics(ad, bd, fx, fy, cx, cy, skew, f)
        pts[2, i] = zc
    near = np.inf
    vmin = np.inf
    vmax = -np.inf
    for i in range(m):
        near = min(near, pts[2, i])
        vmin = min(vmin, pts[1, i])
        vmax = max(vmax, pts[1, i])
    if near < NEAR_MM:
        return near, np.inf, -np.inf
    return near, vmin, vmax


@kernel(inline="always")
def _edge_rows(
    pts: np.ndarray,
    a: int,
    b: int,
    first: np.ndarray,
    last: np.ndarray,
    r_lo: int,
    r_hi: int,
    lo: np.ndarray,
    hi: np.ndarray,
) -> None:
    """Widen ``lo[r], hi[r]`` to the u where the segment from point a to point b of pts
    (>= 2, 2K) meets row r, for its rows inside ``r_lo..r_hi``; ``first[i]`` and ``last[i]``
    are the ceiling and floor of point i's v, clamped (:func:`_cone_extent`)."""
    u0, v0, u1, v1 = pts[0, a], pts[1, a], pts[0, b], pts[1, b]
    if v1 < v0:
        u0, v0, u1, v1 = u1, v1, u0, v0
        a, b = b, a
    ra = max(first[a], r_lo)
    rb = min(last[b], r_hi)
    if ra > rb:
        return
    if v1 == v0:
        lo[ra] = min(lo[ra], u0, u1)
        hi[ra] = max(hi[ra], u0, u1)
        return
    slope = (u1 - u0) / (v1 - v0)
    for r in range(ra, rb + 1):
        u = u0 + (r - v0) * slope
        lo[r] = min(lo[r], u)
        hi[r] = max(hi[r], u)


@kernel(inline="always")
def _cross(pts: np.ndarray, a: int, b: int) -> float:
    """``u_a v_b - u_b v_a`` of points a and b of pts: a term of the shoelace (doubled signed)
    area of a ring."""
    return pts[0, a] * pts[1, b] - pts[0, b] * pts[1, a]


@kernel(inline="always")
def _face_turn(pts: np.ndarray, k: int, i: int, j: int) -> float:
    """Signed (doubled) area of side face i of the projected cone, ``(a_i, a_j, b_j, b_i)``
    with a, b the two rings and j = i + 1 (0 for the last): the cross product of its diagonals
    (right for triangles too). j is passed so that a loop over i < K - 1 has no branch."""
    du = pts[0, k + j] - pts[0, i]
    dv = pts[1, k + j] - pts[1, i]
    eu = pts[0, k + i] - pts[0, j]
    ev = pts[1, k + i] - pts[1, j]
    return du * ev - dv * eu


@kernel(inline="always")
def _index_span(lo: float, hi: float, n: int) -> tuple[int, int]:
    """Indices ``i0..i1`` (clipped to ``0..n-1``; none when i0 > i1) of the pixels whose centres
    lie in ``[lo, hi]``: the columns of a row's span, or the rows of a cone. Clamped to
    ``[-1, n]`` on both sides before the conversion, so no value (far-off, or the +-inf of a
    row no edge met) can overflow an int."""
    bound = float(n)
    i0 = max(int(np.ceil(min(max(lo, -1.0), bound))), 0)
    i1 = min(int(np.floor(max(min(hi, bound), -1.0))), n - 1)
    return i0, i1


@kernel(error_model="numpy")
def _cone_extent(
    pts: np.ndarray,
    k: int,
    vmin: float,
    vmax: float,
    h: int,
    lo: np.ndarray,
    hi: np.ndarray,
    first: np.ndarray,
    last: np.ndarray,
    turns: np.ndarray,
) -> tuple[int, int]:
    """Row by row, the extent in u of the projection of one cone (the hull of its rings).

    pts (>= 2, 2K): u and v of ring 0 then ring 1, sample k of both rings on one generator line;
    vmin, vmax their smallest and largest v (:func:`_project_rings`); h the image height; lo,
    hi (>= h,) float64, +inf and -inf on entry (the caller puts back the returned rows when it
    has read them: resetting them in its own row loop is cheaper than a loop here, which the
    compiler turns into scatter stores; 0.45 us per view-evaluation at 1/2); first, last (2K,)
    int64 and turns (K,) float64, work space (three arrays: the two rows of one 2-D array cost
    0.9 us per view-evaluation more, presumably as the compiler cannot tell them apart).

    Returns ``(r0, r1)``: row r in ``r0..r1`` (clipped to the image) meets the projection in u
    from ``lo[r]`` to ``hi[r]`` (the pixel columns are :func:`_index_span` of them); ``r0 > r1``
    when no row is in the image, and then lo and hi are untouched.

    The sampled cone is a convex polyhedron whose side faces are planar trapezoids (both rings
    are the same ellipse scaled, in parallel planes), so the outline of its image is made of its
    own edges between a face seen from the front and one seen from the back (by the sign of the
    face's projected area, :func:`_face_turn` for the sides): generators and ring edges. Every
    edge of the polyhedron lies inside the image of the hull, so each row's span is the extent
    of those edges in that row (an extra edge changes nothing); no sorting, no hull.

    The points' first and last rows and the side faces' signs are found first, each in a
    branch-free loop of its own, then read by each edge (0.3 us less per view-evaluation at 1/2
    than finding them edge by edge; the same numbers).
    """
    r0, r1 = _index_span(vmin, vmax, h)
    if r0 > r1:
        return 0, -1
    bound = float(h)  # clamped before the conversion, so far-off points cannot overflow an int
    for i in range(2 * k):
        v = min(max(pts[1, i], -1.0), bound)
        first[i] = int(np.ceil(v))
        last[i] = int(np.floor(v))
    # A face is seen from the front or back by the sign of its projected area, its vertices in
    # the surface's order: side face i is (a_i, a_i+1, b_i+1, b_i), so cap 0 runs against ring
    # 0's sample order and cap 1 along ring 1's. An edge is outline where its faces differ.
    area0 = 0.0
    area1 = 0.0
    for i in range(k - 1):
        area0 += _cross(pts, i, i + 1)
        area1 += _cross(pts, k + i, k + i + 1)
    area0 += _cross(pts, k - 1, 0)
    area1 += _cross(pts, 2 * k - 1, k)
    for i in range(k - 1):
        turns[i] = np.sign(_face_turn(pts, k, i, i + 1))
    turns[k - 1] = np.sign(_face_turn(pts, k, k - 1, 0))
    face0 = -np.sign(area0)
    face1 = np.sign(area1)
    prev = turns[k - 1]
    for i in range(k):
        j = i + 1 if i + 1 < k else 0
        turn = turns[i]
        if turn != prev:  # generator i, between side faces i - 1 and i
            _edge_rows(pts, i, k + i, first, last, r0, r1, lo, hi)
        if turn != face0:  # ring 0's edge i, between side face i and cap 0
            _edge_rows(pts, i, j, first, last, r0, r1, lo, hi)
        if turn != face1:  # ring 1's edge i, between side face i and cap 1
            _edge_rows(pts, k + i, k + j, first, last, r0, r1, lo, hi)
        prev = turn
    return r0, r1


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
    local = _local_rings(ends, axes, radii, ring)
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
            _compose(rot[s, p], org[s, p], cam, mt)
            near, vmin, vmax = _project_rings(mt, local[p], cam, f, pts)
            if labels:
                depths[p] = pts[2].mean()
            if near < NEAR_MM:
                rows[p, 0], rows[p, 1] = 0, -1
            else:
                rows[p, 0], rows[p, 1] = _cone_extent(
                    pts, k, vmin, vmax, h, lo[p], hi[p], first, last, turns
                )
        order = np.argsort(-depths) if labels else np.arange(n_parts)
        for i in range(n_parts):
            p = order[i]
            value = p + 1 if labels else 1
            for r in range(rows[p, 0], rows[p, 1] + 1):
                c0, c1 = _index_span(lo[p, r], hi[p, r], w)
                for c in range(c0, c1 + 1):
                    out[s, r, c] = value
