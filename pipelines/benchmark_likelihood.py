"""Benchmark sections on the likelihood: evaluations per second, the kernel's time split, and
forward kinematics (used by ``pipelines/benchmark.py``)."""

from __future__ import annotations

import numba as nb
import numpy as np
from benchmark_common import Clip, median_seconds

from humantrack.body.kinematics import forward_kinematics
from humantrack.cones import (
    camera_parameters,
    compose,
    cone_arrays,
    cone_extent,
    index_span,
    local_rings,
    project_rings,
    ring_samples,
)
from humantrack.likelihood import _counting_kernels
from humantrack.likelihood.counting import multiview_counts, prepare_silhouettes
from humantrack.likelihood.silhouette import overlap_counts
from humantrack.render._reference import render_masks_reference
from humantrack.render.rasterize import block_downsample, rasterize_poses

SCALES = (1, 2, 4)


def likelihood_rows(clip: Clip, repeats: int, n: int = 200, n_numpy: int = 3) -> list[dict]:
    """Evaluations per second of one view's counts at every scale, by every path."""
    states = clip.particles(n)
    poses = forward_kinematics(states, clip.shape)  # the same for every path, not timed
    few = forward_kinematics(states[:n_numpy], clip.shape)
    cam = clip.cameras[0]
    rows = []
    for scale in SCALES:
        small = block_downsample(clip.masks[0][0], scale)
        views = prepare_silhouettes([cam], [small], scale)  # once per frame in the tracker

        def scanline(points: int, parallel: bool, views=views) -> np.ndarray:  # noqa: ANN001
            return multiview_counts(poses, clip.shape, [cam], views, points, parallel)[:, 0]

        def masks(scale: int = scale, small: np.ndarray = small) -> np.ndarray:
            return overlap_counts(rasterize_poses(poses, clip.shape, cam, scale), small)

        def numpy_reference(scale: int = scale, small: np.ndarray = small) -> np.ndarray:
            return overlap_counts(render_masks_reference(few, clip.shape, cam, scale), small)

        if not np.array_equal(scanline(16, False), masks()):
            raise AssertionError(f"scan-line and mask counts differ at 1/{scale}")
        seconds = {
            "masks (16 points)": median_seconds(masks, repeats),
        }
        for points in (16, 8):
            for parallel, label in ((False, "1 thread"), (True, "threads")):
                seconds[f"scanline {points} points, {label}"] = median_seconds(
                    lambda p=points, q=parallel: scanline(p, q), repeats
                )
        rate = {k: n / v for k, v in seconds.items()}
        t_np = median_seconds(numpy_reference, max(1, repeats // 3), warmup=0)
        rate["numpy reference (16 points)"] = n_numpy / t_np
        h, w = small.shape
        for method, r in rate.items():
            rows.append(
                {
                    "scale": scale,
                    "image": f"{w}x{h}",
                    "method": method,
                    "evals_per_s": r,
                    "us_per_eval": 1e6 / r,
                    "speedup_vs_masks": r / rate["masks (16 points)"],
                    "speedup_vs_numpy": r / rate["numpy reference (16 points)"],
                }
            )
    return rows


@nb.njit(cache=False, error_model="numpy")
def _staged_counts(rot, org, local, cams, f, sil_bits, sizes, stages, out):  # noqa: ANN001
    """``_counting_kernels._count_range`` for all states in one thread, stopped after ``stages``
    steps (1: compose and project; 2: and the cones' row extents; 3: and the columns, bits and their
    counts, the whole kernel). Mirrors the library's loop for timing only; stage 3 is checked
    against it."""
    n_parts, m = local.shape[0], local.shape[2]
    h_max, n_words = sil_bits.shape[1], sil_bits.shape[2]
    mt = np.empty(12)
    pts = np.empty((3, m))
    lo = np.full(h_max, np.inf)
    hi = np.full(h_max, -np.inf)
    first = np.empty(m, dtype=np.int64)
    last = np.empty(m, dtype=np.int64)
    turns = np.empty(m // 2)
    bits = np.zeros((h_max, n_words), dtype=np.uint64)
    wlo = np.full(h_max, n_words, dtype=np.int64)
    whi = np.full(h_max, -1, dtype=np.int64)
    sink = 0.0
    for k in range(cams.shape[0]):
        cam = cams[k]
        h, w = sizes[k, 0], sizes[k, 1]
        for s in range(rot.shape[0]):
            top, bottom = h, -1
            for p in range(n_parts):
                compose(rot[s, p], org[s, p], cam, mt)
                near, vmin, vmax = project_rings(mt, local[p], cam, f, pts)
                if near < 10.0:
                    continue
                if stages == 1:
                    sink += pts[0, 0] + vmin
                    continue
                r0, r1 = cone_extent(pts, m // 2, vmin, vmax, h, lo, hi, first, last, turns)
                if stages == 2:  # read and reset the rows, as the column loop does
                    for r in range(r0, r1 + 1):
                        sink += hi[r] - lo[r]
                        lo[r] = np.inf
                        hi[r] = -np.inf
                    continue
                for r in range(r0, r1 + 1):
                    c0, c1 = index_span(lo[r], hi[r], w)
                    lo[r] = np.inf
                    hi[r] = -np.inf
                    if c0 <= c1:
                        _counting_kernels._set_bits(bits, r, c0, c1)
                        wlo[r] = min(wlo[r], c0 >> 6)
                        whi[r] = max(whi[r], c1 >> 6)
                if r0 <= r1:
                    top, bottom = min(top, r0), max(bottom, r1)
            if stages == 3:
                out[s, k, 0], out[s, k, 1] = _counting_kernels._union_counts(
                    bits, sil_bits[k], top, bottom, wlo, whi
                )
    return sink


def kernel_split_rows(clip: Clip, repeats: int, n: int = 200) -> list[dict]:
    """Microseconds per view-evaluation of each step of the counting kernel (projection, row
    extents, columns + bits + counts), in one thread,
    for 200 particles in the rig's views (the tracker's layer)."""
    poses = forward_kinematics(clip.particles(n), clip.shape)
    rot, org = np.ascontiguousarray(poses.rotations), np.ascontiguousarray(poses.origins)
    cams = np.stack([camera_parameters(c) for c in clip.cameras])
    ends, axes, radii = cone_arrays(clip.shape)
    rows = []
    for scale in SCALES:
        views = prepare_silhouettes(clip.cameras, clip.masks[0], scale)
        for points in (16, 8):
            local = local_rings(ends, axes, radii, ring_samples(points))
            out = np.zeros((n, len(cams), 2), np.int64)
            args = (rot, org, local, cams, float(scale), views.bits, views.sizes)
            _staged_counts(*args, 3, out)
            expected = multiview_counts(poses, clip.shape, clip.cameras, views, points, False)
            if not np.array_equal(out, expected):
                raise AssertionError("the staged timing kernel no longer matches the library's")
            per_eval = [
                median_seconds(lambda st=st, a=args, o=out: _staged_counts(*a, st, o), repeats)
                / (n * len(cams))
                for st in (1, 2, 3)
            ]
            rows.append(
                {
                    "scale": scale,
                    "ring_points": points,
                    "projection_us": 1e6 * per_eval[0],
                    "extents_us": 1e6 * (per_eval[1] - per_eval[0]),
                    "bits_counting_us": 1e6 * (per_eval[2] - per_eval[1]),
                    "total_us": 1e6 * per_eval[2],
                }
            )
    return rows


def kinematics_rows(clip: Clip, repeats: int, n: int = 200) -> list[dict]:
    """Forward kinematics of ``n`` states per second (once per layer, shared by all views)."""
    states = clip.particles(n)
    t = median_seconds(lambda: forward_kinematics(states, clip.shape), repeats)
    return [{"states": n, "states_per_s": n / t, "ms_per_call": 1e3 * t}]
