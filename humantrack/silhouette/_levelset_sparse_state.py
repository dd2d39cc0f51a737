"""The start state of the pixel-list level set (:mod:`~humantrack.silhouette._levelset_sparse`).

:class:`SparseState` holds every array that ``_sparse_iterate`` works on, built by the kernel
:func:`_start` from the initial mask: the re-initialisation of its ``+-1/2`` field (the values of
``Redistance``), the pixel lists and, for an integer-valued feature (:func:`integer_valued`),
the window-sum tables (:func:`_window_tables`).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from humantrack._jit import kernel
from humantrack.silhouette._levelset_kernels import _box, _integrals
from humantrack.silhouette._levelset_sparse import (
    INSIDE,
    N_BAND,
    N_FRONT,
    N_NEAR,
    OUTSIDE,
    STAMP,
    _band_list,
    _redistance,
)

#: Largest magnitude below which float64 holds every integer (window sums stay exact).
EXACT_INTEGER = 2.0**53


@kernel
def integer_valued(feature: np.ndarray) -> bool:
    """Whether the window sums of ``feature`` (h, w) float64 are exact in float64 in any order.

    True when every value is an integer and the sum of all magnitudes stays below 2^53 (then
    every partial sum of any window is an exactly represented integer).
    """
    total = 0.0
    for x in feature.ravel():
        if x != math.floor(x):
            return False
        total += abs(x)
    return total < EXACT_INTEGER


@kernel
def _window_tables(
    count_in: np.ndarray,
    sum_in: np.ndarray,
    sum_all: np.ndarray,
    rad: int,
    active: np.ndarray,
    win_count: np.ndarray,
    win_sum: np.ndarray,
    win_all: np.ndarray,
    win_area: np.ndarray,
) -> None:
    """Window sums at the pixels of the active box (4,) ``r0, r1, c0, c1`` from integral
    images (h + 1, w + 1) into (h, w) tables (the other pixels are not written).

    The window of (r, c) is rows ``r - rad .. r + rad`` and columns ``c - rad .. c + rad``
    clipped to the ROI; win_count, win_sum and win_all receive its :func:`_box` sums of
    count_in, sum_in and sum_all, win_area its pixel count, as the band update computes them.
    """
    h, w = win_count.shape
    for r in range(active[0], active[1]):
        top = max(r - rad, 0)
        bottom = min(r + rad + 1, h)
        for c in range(active[2], active[3]):
            left = max(c - rad, 0)
            right = min(c + rad + 1, w)
            win_count[r, c] = _box(count_in, top, bottom, left, right)
            win_sum[r, c] = _box(sum_in, top, bottom, left, right)
            win_all[r, c] = _box(sum_all, top, bottom, left, right)
            win_area[r, c] = float((bottom - top) * (right - left))


@kernel
def _start(
    inside: np.ndarray,
    feature: np.ndarray,
    phi: np.ndarray,
    stepped: np.ndarray,
    sum_all: np.ndarray,
    count_in: np.ndarray,
    sum_in: np.ndarray,
    win_count: np.ndarray,
    win_sum: np.ndarray,
    win_all: np.ndarray,
    win_area: np.ndarray,
    side: np.ndarray,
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
    active: np.ndarray,
    far: float,
    window: int,
    incremental: bool,
) -> None:
    """The state of ``_sparse_iterate`` for the mask ``inside`` (h, w) bool.

    phi receives the re-initialisation of ``+-1/2`` (``Redistance(shape, far)(np.where(inside,
    -0.5, 0.5), phi)``, the same values: the candidates are the mask's boundary pixels and
    every other pixel starts at ``+-far``) and stepped a copy; side, the lists and counts follow
    (arrays as ``_sparse_iterate``'s; mark is not read). With ``incremental`` the window-sum
    tables are filled from the integral images (``_integrals`` then ``_box``).
    """
    h, w = inside.shape
    for r in range(h):
        for c in range(w):
            stepped[r, c] = -0.5 if inside[r, c] else 0.5
            phi[r, c] = -far if inside[r, c] else far
            side[r, c] = INSIDE if inside[r, c] else OUTSIDE
            dist2[r, c] = math.inf
    cand = lists[1]
    n_cand = 0
    for r in range(h):
        for c in range(w):
            here = inside[r, c]
            if (
                (c > 0 and inside[r, c - 1] != here)
                or (c + 1 < w and inside[r, c + 1] != here)
                or (r > 0 and inside[r - 1, c] != here)
                or (r + 1 < h and inside[r + 1, c] != here)
            ):
                cand[n_cand, 0] = r
                cand[n_cand, 1] = c
                n_cand += 1
    n_front, n_near = _redistance(
        stepped, phi, side, dist2, cand, n_cand, near, 0, front, foot, new_foot, lists[2],
        values[0], far, window,
    )  # fmt: skip
    for k in range(n_near):
        near[k, 0] = lists[2][k, 0]
        near[k, 1] = lists[2][k, 1]
    for r in range(h):
        for c in range(w):
            stepped[r, c] = phi[r, c]
    counts[N_FRONT] = n_front
    counts[N_NEAR] = n_near
    counts[N_BAND] = _band_list(phi, near, n_near, band, active, band_px)
    counts[STAMP] = 0
    if incremental:
        _integrals(inside, feature, count_in, sum_in)
        _window_tables(
            count_in, sum_in, sum_all, rad, active, win_count, win_sum, win_all, win_area
        )


class SparseState:
    """The arrays of ``_sparse_iterate`` for the ROI mask ``inside`` (updated in place).

    Parameters
    ----------
    inside : (h, w) bool ndarray
        Initial mask; the iterations update it in place.
    feature : (h, w) float64 ndarray
    radius, band, active, far
        As :func:`~humantrack.silhouette._levelset_kernels._iterate`.
    incremental : bool, optional
        Keep window-sum tables (exact for an integer-valued feature, see the module notes);
        default: :func:`integer_valued`.

    Attributes
    ----------
    phi : (h, w) float64 ndarray
        The re-initialised signed distance of the initial mask (see :func:`_start`), then of
        the current contour.
    """

    def __init__(
        self,
        inside: np.ndarray,
        feature: np.ndarray,
        radius: int,
        band: float,
        active: np.ndarray,
        far: float,
        incremental: bool | None = None,
    ) -> None:
        h, w = inside.shape
        n = h * w
        self.window = max(int(far) - 1, 1)
        self.incremental = integer_valued(feature) if incremental is None else bool(incremental)
        self.phi = np.empty((h, w))
        self.stepped = np.empty((h, w))
        self.sum_all = cv2.integral(feature, sdepth=cv2.CV_64F)
        self.sum_in = np.empty((h + 1, w + 1))
        self.count_in = np.empty((h + 1, w + 1))
        table = (h, w) if self.incremental else (1, 1)
        self.win_count = np.empty(table)
        self.win_sum = np.empty(table)
        self.win_all = np.empty(table)
        self.win_area = np.empty(table)
        self.side = np.empty((h, w), dtype=np.uint8)
        self.mark = np.zeros((h, w), dtype=np.int32)
        self.dist2 = np.empty((h, w))
        self.front = np.empty((n, 2), dtype=np.int32)
        self.foot = np.empty((n, 4))
        self.near = np.empty((n, 2), dtype=np.int32)
        self.band_px = np.empty((n, 2), dtype=np.int32)
        self.lists = np.empty((3, n, 2), dtype=np.int32)
        self.new_foot = np.empty((n, 4))
        self.values = np.empty((2, n))
        self.counts = np.zeros(4, dtype=np.int64)
        _start(
            inside, feature, self.phi, self.stepped, self.sum_all, self.count_in, self.sum_in,
            self.win_count, self.win_sum, self.win_all, self.win_area, self.side, self.dist2,
            self.front, self.foot, self.near, self.band_px, self.lists, self.new_foot,
            self.values, self.counts, int(radius), float(band), active, float(far), self.window,
            self.incremental,
        )  # fmt: skip

    def arrays(self) -> tuple:
        """The arrays of ``_sparse_iterate`` after phi, stepped, inside and feature."""
        return (
            self.sum_all, self.sum_in, self.count_in, self.win_count, self.win_sum,
            self.win_all, self.win_area, self.side, self.mark, self.dist2, self.front,
            self.foot, self.near, self.band_px, self.lists, self.new_foot, self.values, self.counts,
        )  # fmt: skip
