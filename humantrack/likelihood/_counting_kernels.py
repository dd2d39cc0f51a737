"""Numba kernels of the scan-line silhouette counts (private: inputs are trusted, see
:func:`humantrack.likelihood.counting.multiview_counts` for the checked public wrapper).

The counts ``|M|`` and ``|M and S|`` of a model mask ``M`` against a silhouette ``S`` are found
without drawing ``M`` pixel by pixel, from the pieces the rasteriser draws with
(:mod:`humantrack.cones`: the composed camera-from-part transform, the lens model and each cone's
row extents from its outline edges, ``cone_extent``), so the counts equal those of the drawn
masks exactly. Each part's spans are OR-ed into a row-wise bit mask (64 columns per word), and
the union is counted word by word: ``|M|`` as the bits set, ``|M and S|`` as the bits set in the
AND with the silhouette packed the same way. Only the touched words are counted and cleared.

The rings' part-frame points are computed once per call, and for each state, part and view the
two transforms are composed once (``compose``).

Where the time goes (``pipelines/benchmark.py`` prints the split): projecting the 2K ring
points, the spans (growing with the rows the body covers) and the bit counting.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba import types
from numba.extending import intrinsic, overload

from humantrack._jit import kernel
from humantrack.cones import (
    NEAR_MM,
    compose,
    cone_extent,
    index_span,
    local_rings,
    project_rings,
)

_ALL = np.uint64(0xFFFFFFFFFFFFFFFF)


def _popcount(x: np.uint64) -> int:
    """Number of set bits of a uint64.

    In Python (the ``py_func`` of the kernels that call it) this counts the binary digits; in
    compiled code it is LLVM's ``ctpop`` (:func:`_ctpop`), one ``popcnt`` instruction on x86-64
    where a shift-and-add reduction takes a dozen.
    """
    return bin(int(x)).count("1")


@intrinsic
def _ctpop(typingctx, x):
    """LLVM's population count of a uint64, as an int64 (the counts' type), for compiled code
    only; a signed or narrower argument does not type."""
    if not (isinstance(x, types.Integer) and x.bitwidth == 64 and not x.signed):
        return None

    def codegen(context, builder, signature, args):
        return builder.ctpop(args[0])  # i64 either way: the signature only names the sign

    return types.int64(x), codegen


@overload(_popcount, inline="always")
def _popcount_compiled(x):
    def impl(x):
        return _ctpop(x)

    return impl


@kernel(inline="always")
def _set_bits(bits: np.ndarray, r: int, first: int, last: int) -> None:
    """Set bits ``first..last`` (columns, first <= last) of packed row r of bits (h, W64) uint64
    (the 2-D array and a row index: a row view per call costs more than the bits)."""
    w0 = first >> 6
    w1 = last >> 6
    low = _ALL << np.uint64(first & 63)
    high = _ALL >> np.uint64(63 - (last & 63))
    if w0 == w1:
        bits[r, w0] |= low & high
        return
    bits[r, w0] |= low
    for j in range(w0 + 1, w1):
        bits[r, j] = _ALL
    bits[r, w1] |= high


@kernel(error_model="numpy")
def _union_counts(
    bits: np.ndarray,
    sil: np.ndarray,
    top: int,
    bottom: int,
    wlo: np.ndarray,
    whi: np.ndarray,
) -> tuple[int, int]:
    """``|M|`` and ``|M and S|`` of the model bits in rows ``top..bottom``, clearing them.

    bits (>= h, W64) uint64 the model's union, set in words ``wlo[r]..whi[r]`` of row r (none
    when ``wlo[r] > whi[r]``); sil (>= h, W64) uint64 the silhouette packed the same way. On
    return ``bits`` is zero and ``wlo``/``whi`` are reset to empty for those rows.
    """
    area = 0
    inter = 0
    big = bits.shape[1]
    for r in range(top, bottom + 1):
        for j in range(wlo[r], whi[r] + 1):
            m = bits[r, j]
            area += _popcount(m)
            inter += _popcount(m & sil[r, j])
            bits[r, j] = 0
        wlo[r] = big
        whi[r] = -1
    return area, inter


@kernel(nogil=True, error_model="numpy")
def _count_range(
    rot: np.ndarray,
    org: np.ndarray,
    local: np.ndarray,
    cams: np.ndarray,
    f: float,
    sil_bits: np.ndarray,
    sizes: np.ndarray,
    start: int,
    stop: int,
    out: np.ndarray,
) -> None:
    """Counts of states ``start..stop - 1`` in every view into ``out`` (see
    :func:`_multiview_counts`)."""
    n_parts, m = local.shape[0], local.shape[2]
    n_views = cams.shape[0]
    h_max, n_words = sil_bits.shape[1], sil_bits.shape[2]
    mt = np.empty(12)
    pts = np.empty((3, m))
    first = np.empty(m, dtype=np.int64)
    last = np.empty(m, dtype=np.int64)
    turns = np.empty(m // 2)
    lo = np.full(h_max, np.inf)  # kept at +-inf between parts (cone_extent)
    hi = np.full(h_max, -np.inf)
    bits = np.zeros((h_max, n_words), dtype=np.uint64)
    wlo = np.full(h_max, n_words, dtype=np.int64)
    whi = np.full(h_max, -1, dtype=np.int64)
    # Views outside, states inside: one view's silhouette bits stay in the nearest cache.
    for k in range(n_views):
        cam = cams[k]
        h = sizes[k, 0]
        w = sizes[k, 1]
        for s in range(start, stop):
            top = h
            bottom = -1
            for p in range(n_parts):
                compose(rot[s, p], org[s, p], cam, mt)
                near, vmin, vmax = project_rings(mt, local[p], cam, f, pts)
                if near < NEAR_MM:
                    continue
                r0, r1 = cone_extent(pts, m // 2, vmin, vmax, h, lo, hi, first, last, turns)
                for r in range(r0, r1 + 1):
                    c0, c1 = index_span(lo[r], hi[r], w)
                    lo[r] = np.inf
                    hi[r] = -np.inf
                    if c0 <= c1:
                        _set_bits(bits, r, c0, c1)
                        wlo[r] = min(wlo[r], c0 >> 6)
                        whi[r] = max(whi[r], c1 >> 6)
                if r0 <= r1:
                    top = min(top, r0)
                    bottom = max(bottom, r1)
            out[s, k, 0], out[s, k, 1] = _union_counts(bits, sil_bits[k], top, bottom, wlo, whi)


@kernel(parallel=True, nogil=True)
def _multiview_counts(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cams: np.ndarray,
    f: float,
    ring: np.ndarray,
    sil_bits: np.ndarray,
    sizes: np.ndarray,
    n_chunks: int,
    out: np.ndarray,
) -> None:
    """Counts of every state's model mask against the silhouette of every view, no masks drawn.

    rot (N, P, 3, 3), org (N, P, 3); ends (P, 2, 3); axes (P, 2, 3); radii (P, 2, 2); cams
    (V, 22) packed cameras; f the scale; ring (K, 2); sil_bits (V, h_max, W64) uint64 each view's S
    packed 64 columns per word (view k's own (h, w) = ``sizes[k]`` in the top-left corner);
    n_chunks >= 1: the states are split into this many chunks, each with its own scratch, run in
    parallel; out (N, V, 2) int64: ``out[i, k] = (|M_ik|, |M_ik and S_k|)``.
    """
    n_states = rot.shape[0]
    local = local_rings(ends, axes, radii, ring)
    for chunk in nb.prange(n_chunks):
        first = chunk * n_states // n_chunks
        last = (chunk + 1) * n_states // n_chunks
        _count_range(rot, org, local, cams, f, sil_bits, sizes, first, last, out)


@kernel(nogil=True)
def _multiview_counts_serial(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cams: np.ndarray,
    f: float,
    ring: np.ndarray,
    sil_bits: np.ndarray,
    sizes: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`_multiview_counts` in the calling thread (for small batches).

    A separate function, not ``njit(_multiview_counts.py_func)``: Numba's cache index does not
    tell a parallel compile from a serial one of the same function.
    """
    local = local_rings(ends, axes, radii, ring)
    _count_range(rot, org, local, cams, f, sil_bits, sizes, 0, rot.shape[0], out)
