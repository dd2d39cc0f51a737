"""Numba kernels of a projected cone's row extents, from its outline edges (shared by the
rasteriser and the scan-line counts through :mod:`humantrack.cones`).

The points come from :func:`~humantrack.cones.project_rings`. The kernels trust their inputs:
the wrappers check shapes and dtypes.
"""

from __future__ import annotations

import numpy as np

from humantrack._jit import kernel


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
    are the ceiling and floor of point i's v, clamped (:func:`cone_extent`)."""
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
def index_span(lo: float, hi: float, n: int) -> tuple[int, int]:
    """Indices ``i0..i1`` (clipped to ``0..n-1``; none when i0 > i1) of the pixels whose centres
    lie in ``[lo, hi]``: the columns of a row's span, or the rows of a cone. Clamped to
    ``[-1, n]`` on both sides before the conversion, so no value (far-off, or the +-inf of a
    row no edge met) can overflow an int."""
    bound = float(n)
    i0 = max(int(np.ceil(min(max(lo, -1.0), bound))), 0)
    i1 = min(int(np.floor(max(min(hi, bound), -1.0))), n - 1)
    return i0, i1


@kernel(error_model="numpy")
def cone_extent(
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
    vmin, vmax their smallest and largest v (:func:`project_rings`); h the image height; lo,
    hi (>= h,) float64, +inf and -inf on entry (the caller puts back the returned rows when it
    has read them: resetting them in its own row loop is cheaper than a loop here, which the
    compiler turns into scatter stores; 0.45 us per view-evaluation at 1/2); first, last (2K,)
    int64 and turns (K,) float64, work space (three arrays: the two rows of one 2-D array cost
    0.9 us per view-evaluation more, presumably as the compiler cannot tell them apart).

    Returns ``(r0, r1)``: row r in ``r0..r1`` (clipped to the image) meets the projection in u
    from ``lo[r]`` to ``hi[r]`` (the pixel columns are :func:`index_span` of them); ``r0 > r1``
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
    r0, r1 = index_span(vmin, vmax, h)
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
