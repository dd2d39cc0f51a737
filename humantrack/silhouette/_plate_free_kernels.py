"""Numba kernels of the plate-free background (:mod:`humantrack.silhouette.plate_free`).

Two per-pixel estimators over a stack of S sampled frames:

``_masked_median``
    Per pixel and channel, the median and the median absolute deviation (Rousseeuw and Croux,
    JASA 1993) of the *lit group* of the frames kept at the pixel. The lit group drops kept
    samples darker than ``epsilon`` times the brightness that at least ``support`` of them
    reach: a cast shadow only darkens what it falls on (Cucchiara et al., IEEE TPAMI 2003), so
    where a still person's shadow covers a pixel in most frames the median of the lit group is
    the unshadowed floor. ``epsilon = 0`` keeps every kept sample (the plain masked median).
``_relabel``
    Where the person covered a pixel in most frames its median is the person. The background
    behind a person continues the background around them (the spatial-continuity argument of
    background initialisation by block selection: Reddy, Sanderson and Lovell, "A low-complexity
    algorithm for static background estimation from cluttered image sequences in surveillance
    contexts", EURASIP JIVP 2011). For each candidate pixel the kernel takes reference colours
    from the certain background along 16 rays; a colour's distance to them is the median over
    the rays of its smallest difference (8-bit levels, largest channel) to a reference of the
    ray, so a colour must continue the background in most directions, not in one. The kernel
    keeps the samples within ``tau`` of the references, and of those the lit group.
``_reference_distances``
    Measures ``tau``: the same distance for samples of known background.
``_within``
    The test ``distance <= tau`` of ``_relabel`` without the sort of the rays' distances, and
    with early exits; the same answer bit for bit (tested against ``_distance``).

Brightness is the largest channel (the V of HSV). The kernels trust their inputs: the wrappers
check shapes and dtypes and allocate the outputs.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from humantrack._jit import kernel

#: Directions of the rays along which reference colours are taken (equally spaced angles).
N_RAYS = 16
#: Reference pixels taken per ray: the first certain pixels met, in order.
REFS_PER_RAY = 4
#: Unit steps (dx, dy) of the rays.
RAY_STEPS = np.array(
    [(math.cos(a), math.sin(a)) for a in np.linspace(0.0, 2.0 * math.pi, N_RAYS, endpoint=False)]
)


@kernel()
def _median_sorted(values: np.ndarray, n: int) -> float:
    """Median of the first n entries of ``values``, sorted in place (n >= 1)."""
    values[:n].sort()
    half = n // 2
    if n % 2:
        return values[half]
    return 0.5 * (values[half - 1] + values[half])


@kernel()
def _lit_group(
    stack: np.ndarray, r: int, c: int, keep: np.ndarray, epsilon: float, support: float, hist
) -> int:
    """Drop from ``keep`` the samples darker than ``epsilon`` times the brightness that
    ``max(2, ceil(support n))`` kept samples reach (all of them when fewer are kept); return
    the number left. ``hist`` is int64 scratch (256,), all zero on entry and on return: that
    brightness is read off a histogram of the 8-bit brightness levels, not a sort."""
    n = 0
    for t in range(stack.shape[0]):
        if keep[t]:
            n += 1
    if n == 0 or epsilon <= 0.0:
        return n
    need = min(max(2, int(math.ceil(support * n))), n)
    for t in range(stack.shape[0]):
        if keep[t]:
            hist[max(stack[t, r, c, 0], stack[t, r, c, 1], stack[t, r, c, 2])] += 1
    seen = 0
    level = 255
    while True:  # the need-th brightest level (the (n - need)-th of the ascending sort)
        seen += hist[level]
        if seen >= need:
            break
        level -= 1
    floor = epsilon * float(level)
    left = 0
    for t in range(stack.shape[0]):
        if keep[t]:
            v = max(stack[t, r, c, 0], stack[t, r, c, 1], stack[t, r, c, 2])
            hist[v] = 0
            if v < floor:
                keep[t] = False
            else:
                left += 1
    return left


@kernel()
def _rank_levels(hist: np.ndarray, k1: int, k2: int, low: int) -> tuple[float, float]:
    """The values of ranks k1 <= k2 (0-based, ascending) of the levels counted in ``hist``,
    none of which is below ``low``."""
    seen = 0
    v1 = -1.0
    for v in range(low, 256):
        seen += hist[v]
        if v1 < 0.0 and seen > k1:
            v1 = float(v)
        if seen > k2:
            return v1, float(v)
    return v1, 255.0


@kernel()
def _rank_deviations(hist: np.ndarray, med: float, k1: int, k2: int) -> tuple[float, float]:
    """The values of ranks k1 <= k2 of the deviations ``|v - med|`` of the counted levels: the
    levels at or above ``med`` (ascending) and below it (descending) merged in order."""
    up = int(math.ceil(med))
    down = up - 1
    seen = 0
    d1 = -1.0
    while True:
        du = up - med if up <= 255 else np.inf
        dd = med - down if down >= 0 else np.inf
        if du <= dd:
            count, dev = hist[up], du
            up += 1
        else:
            count, dev = hist[down], dd
            down -= 1
        seen += count
        if d1 < 0.0 and seen > k1:
            d1 = dev
        if seen > k2:
            return d1, dev


@kernel()
def _median_mad(
    stack: np.ndarray, r: int, c: int, keep: np.ndarray, n: int, hist, medians, mads
) -> None:
    """Per channel, median and MAD of the n kept samples of pixel (r, c), written.

    8-bit samples: both are read off a 256-bin histogram (``hist``, int64 scratch, all zero on
    entry and on return; only the bins used are cleared), in O(S + the levels' range) instead
    of two sorts; for even n the median is the mean of the two middle values (NumPy's), and so
    is the MAD."""
    k1, k2 = (n - 1) // 2, n // 2
    for ch in range(3):
        low = 255
        for t in range(stack.shape[0]):
            if keep[t]:
                v = stack[t, r, c, ch]
                hist[v] += 1
                low = min(low, v)
        a, b = _rank_levels(hist, k1, k2, low)
        med = 0.5 * (a + b)
        d1, d2 = _rank_deviations(hist, med, k1, k2)
        medians[r, c, ch] = med
        mads[r, c, ch] = 0.5 * (d1 + d2)
        for t in range(stack.shape[0]):
            if keep[t]:
                hist[stack[t, r, c, ch]] = 0


@kernel(parallel=True)
def _masked_median(
    stack: np.ndarray,
    keep: np.ndarray,
    epsilon: float,
    support: float,
    medians: np.ndarray,
    mads: np.ndarray,
    counts: np.ndarray,
) -> None:
    """Median and MAD over the lit group of the kept frames, every pixel and channel.

    stack (S, H, W, 3) uint8; keep (S, H, W) bool; epsilon and support as in the module notes
    (epsilon = 0: every kept frame); medians and mads (H, W, 3) float32 and counts (H, W) int32,
    written. ``counts[r, c]`` is the number of frames kept at the pixel (before the lit group);
    where it is 0 the medians and mads are NaN. The median of n values is the middle sorted
    value, or the mean of the two middle ones for even n (NumPy's). Parallel over rows.
    """
    n_frames, height, width = stack.shape[0], stack.shape[1], stack.shape[2]
    for r in nb.prange(height):
        hist = np.zeros(256, dtype=np.int64)
        mine = np.empty(n_frames, dtype=np.bool_)
        for c in range(width):
            n = 0
            for t in range(n_frames):
                mine[t] = keep[t, r, c]
                if mine[t]:
                    n += 1
            counts[r, c] = n
            if n == 0:
                for ch in range(3):
                    medians[r, c, ch] = np.nan
                    mads[r, c, ch] = np.nan
                continue
            left = _lit_group(stack, r, c, mine, epsilon, support, hist)
            _median_mad(stack, r, c, mine, left, hist, medians, mads)


@kernel()
def _ray_references(
    r: int,
    c: int,
    certain: np.ndarray,
    colours: np.ndarray,
    start: float,
    out: np.ndarray,
    counts: np.ndarray,
) -> int:
    """Colours of the first REFS_PER_RAY certain pixels on each ray from (r, c), starting
    ``start`` pixels out (positions rounded to the nearest pixel), written to ``out``
    (N_RAYS, REFS_PER_RAY, 3) with ``counts[d]`` references on ray d; the number of rays with at
    least one reference is returned."""
    height, width = certain.shape
    rays = 0
    for d in range(N_RAYS):
        dx, dy = RAY_STEPS[d, 0], RAY_STEPS[d, 1]
        taken = 0
        s = start
        while taken < REFS_PER_RAY:
            rr = int(math.floor(r + s * dy + 0.5))
            cc = int(math.floor(c + s * dx + 0.5))
            if rr < 0 or cc < 0 or rr >= height or cc >= width:
                break
            if certain[rr, cc] and (rr != r or cc != c):
                for ch in range(3):
                    out[d, taken, ch] = colours[rr, cc, ch]
                taken += 1
            s += 1.0
        counts[d] = taken
        if taken:
            rays += 1
    return rays


@kernel()
def _ray_table(height: int, width: int) -> np.ndarray:
    """(N_RAYS, n, 2) int64: the (row, column) offset of step s = 1, 2, ..., n of each ray from
    its pixel, ``floor(s dy + 0.5)`` and ``floor(s dx + 0.5)``, with n enough steps for any ray
    to leave an image of ``height`` x ``width`` (one pixel per step). For an integer pixel r,
    ``floor(r + s dy + 0.5) = r + floor(s dy + 0.5)``: the positions of ``_ray_references``
    from 1 pixel out, without its arithmetic per step."""
    n = int(math.sqrt(height * height + width * width)) + 3
    table = np.empty((N_RAYS, n, 2), dtype=np.int64)
    for d in range(N_RAYS):
        dx, dy = RAY_STEPS[d, 0], RAY_STEPS[d, 1]
        for k in range(n):
            s = 1.0 + k
            table[d, k, 0] = int(math.floor(s * dy + 0.5))
            table[d, k, 1] = int(math.floor(s * dx + 0.5))
    return table


@kernel()
def _table_references(
    r: int,
    c: int,
    certain: np.ndarray,
    colours: np.ndarray,
    table: np.ndarray,
    out: np.ndarray,
    counts: np.ndarray,
) -> None:
    """``_ray_references(r, c, certain, colours, 1.0, out, counts)`` read off ``_ray_table``."""
    height, width = certain.shape
    for d in range(N_RAYS):
        taken = 0
        for k in range(table.shape[1]):
            rr = r + table[d, k, 0]
            cc = c + table[d, k, 1]
            if rr < 0 or cc < 0 or rr >= height or cc >= width:
                break
            if certain[rr, cc] and (rr != r or cc != c):
                for ch in range(3):
                    out[d, taken, ch] = colours[rr, cc, ch]
                taken += 1
                if taken == REFS_PER_RAY:
                    break
        counts[d] = taken


@kernel()
def _distance(value: np.ndarray, refs: np.ndarray, counts: np.ndarray, work: np.ndarray) -> float:
    """Median over the rays with references of the smallest largest-channel difference between
    ``value`` (3,) and the ray's references; inf without references. ``work`` is scratch
    (N_RAYS,)."""
    n = 0
    for d in range(N_RAYS):
        if counts[d] == 0:
            continue
        best = np.inf
        for i in range(counts[d]):
            diff = 0.0
            for ch in range(3):
                diff = max(diff, abs(value[ch] - refs[d, i, ch]))
            best = min(best, diff)
        work[n] = best
        n += 1
    if n == 0:
        return np.inf
    return _median_sorted(work, n)


@kernel(parallel=True)
def _reference_distances(
    stack: np.ndarray,
    measured: np.ndarray,
    certain: np.ndarray,
    colours: np.ndarray,
    start: float,
    every: int,
    out: np.ndarray,
) -> None:
    """For every ``every``-th pixel of ``measured`` (in row-major order), the distance of one of
    its samples (frame ``(r + c) % S``) to its ray references (``colours`` at ``certain``
    pixels) taken from ``start`` pixels out: what a background sample scores when its
    surroundings are that far away. out (H, W) float64, NaN elsewhere. Parallel over rows."""
    n_frames, height, width = stack.shape[0], stack.shape[1], stack.shape[2]
    for r in nb.prange(height):
        refs = np.empty((N_RAYS, REFS_PER_RAY, 3))
        counts = np.empty(N_RAYS, dtype=np.int64)
        rays = np.empty(N_RAYS)
        value = np.empty(3)
        for c in range(width):
            out[r, c] = np.nan
            if not measured[r, c] or (r * width + c) % every:
                continue
            if _ray_references(r, c, certain, colours, start, refs, counts) == 0:
                continue
            t = (r + c) % n_frames
            for ch in range(3):
                value[ch] = stack[t, r, c, ch]
            out[r, c] = _distance(value, refs, counts, rays)


@kernel()
def _within(
    value: np.ndarray, refs: np.ndarray, counts: np.ndarray, tau: float, work: np.ndarray
) -> bool:
    """``_distance(value, refs, counts, work) <= tau``, mostly without the distances.

    A ray's distance is at most ``tau`` exactly when one of its references is within ``tau``
    in every channel, so the rays are only counted, each ray's loop ending at its first such
    reference and each reference's at its first channel beyond ``tau``. With n rays the
    median is at most ``tau`` once more than half of them are (odd n: (n + 1) / 2; even n:
    n / 2 + 1), and above it once fewer than n / 2 can be; the loop over the rays stops as
    soon as one of the two is certain. Only for even n with exactly n / 2 rays within ``tau``
    does the average of the two middle distances decide, and :func:`_distance` is asked. The
    result is the same bit for bit. ``work`` is scratch (N_RAYS,)."""
    n = 0
    for d in range(N_RAYS):
        if counts[d]:
            n += 1
    if n == 0:
        return False
    need = n // 2 + 1  # rays within tau that make the median pass for sure
    below = 0
    left = n
    for d in range(N_RAYS):
        if counts[d] == 0:
            continue
        left -= 1
        for i in range(counts[d]):
            close = True
            for ch in range(3):
                if abs(value[ch] - refs[d, i, ch]) > tau:
                    close = False
                    break
            if close:
                below += 1
                break
        if below >= need:
            return True
        if below + left < n - n // 2:  # not even the tie of an even n is reachable
            return False
    if n % 2 or below != n // 2:
        return below >= need
    return _distance(value, refs, counts, work) <= tau


@kernel(parallel=True)
def _relabel(
    stack: np.ndarray,
    candidates: np.ndarray,
    certain: np.ndarray,
    medians: np.ndarray,
    tau: float,
    epsilon: float,
    support: float,
    out_medians: np.ndarray,
    out_mads: np.ndarray,
    passed: np.ndarray,
    median_distance: np.ndarray,
) -> None:
    """The samples of every candidate pixel that continue the certain background around it.

    stack (S, H, W, 3) uint8; candidates and certain (H, W) bool; medians (H, W, 3) float64
    (the plain temporal median: reference colours are read from it at certain pixels, from 1
    pixel out); tau, epsilon, support floats. Written at candidate pixels (-1 or NaN elsewhere):
    ``median_distance`` (H, W) float64, the median's own distance to the references;
    ``passed`` (H, W) int32, the number of samples within ``tau``; ``out_medians`` and
    ``out_mads`` (H, W, 3) float32, median and MAD of the lit group of the passing samples (NaN
    where none passed). Parallel over the candidates (they gather in a few rows, so a split
    by rows would leave a thread idle); a sample's test is :func:`_within`, and a sample of
    the same colour as the frame before it (most of them, in a compressed video of a still
    room) takes that frame's result.
    """
    n_frames, height, width = stack.shape[0], stack.shape[1], stack.shape[2]
    n_candidates = 0
    for r in range(height):
        for c in range(width):
            passed[r, c] = -1
            median_distance[r, c] = np.nan
            for ch in range(3):
                out_medians[r, c, ch] = np.nan
                out_mads[r, c, ch] = np.nan
            if candidates[r, c]:
                n_candidates += 1
    where = np.empty(n_candidates, dtype=np.int64)
    k = 0
    for r in range(height):
        for c in range(width):
            if candidates[r, c]:
                where[k] = r * width + c
                k += 1
    table = _ray_table(height, width)
    # Blocks of candidates, so that each thread's scratch is allocated once per block.
    block = 256
    n_blocks = (n_candidates + block - 1) // block
    for b in nb.prange(n_blocks):
        refs = np.empty((N_RAYS, REFS_PER_RAY, 3))
        counts = np.empty(N_RAYS, dtype=np.int64)
        rays = np.empty(N_RAYS)
        value = np.empty(3)
        hist = np.zeros(256, dtype=np.int64)
        keep = np.empty(n_frames, dtype=np.bool_)
        for k in range(b * block, min((b + 1) * block, n_candidates)):
            r = where[k] // width
            c = where[k] % width
            _table_references(r, c, certain, medians, table, refs, counts)
            for ch in range(3):
                value[ch] = medians[r, c, ch]
            median_distance[r, c] = _distance(value, refs, counts, rays)
            n = 0
            for t in range(n_frames):
                if (
                    t > 0
                    and stack[t, r, c, 0] == stack[t - 1, r, c, 0]
                    and stack[t, r, c, 1] == stack[t - 1, r, c, 1]
                    and stack[t, r, c, 2] == stack[t - 1, r, c, 2]
                ):
                    keep[t] = keep[t - 1]  # the same colour as the frame before: same test
                else:
                    for ch in range(3):
                        value[ch] = stack[t, r, c, ch]
                    keep[t] = _within(value, refs, counts, tau, rays)
                if keep[t]:
                    n += 1
            passed[r, c] = n
            if n == 0:
                continue
            left = _lit_group(stack, r, c, keep, epsilon, support, hist)
            _median_mad(stack, r, c, keep, left, hist, out_medians, out_mads)
