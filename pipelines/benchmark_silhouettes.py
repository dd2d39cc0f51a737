"""Benchmark the silhouette chain per stage at 656 x 490 on this machine, against peers.

Times each stage of the improved chain (eq. 5, eq. 6, the floor test of shadows, component
cleanup, level-set feature, level set) and the baseline on frames of a studio clip (rendered or
taken from the cache), after a warm-up, prints median milliseconds per view-frame and
view-frames per second and, with ``--out``, writes the same medians as a CSV (stage,
median_ms, view_frames_per_s, samples). The floor test judges a frame's views together; its
time per frame is shared out equally over the views.

In the same run, on the same frames:

* OpenCV's MOG2 (``cv2.createBackgroundSubtractorMOG2(detectShadows=True)``, one per camera,
  fed the clip's frames in order) per view-frame, and the improved chain's rate over MOG2's;
* the level set with its earlier row-span kernels (``refine(..., method="spans")``) against the
  pixel-list kernels the chain uses, and their ratio;
* the level set per iteration against scikit-image's ``morphological_chan_vese`` (smoothing 1)
  per iteration, on the person's region (the region of interest ``refine`` works in: the
  largest component group's box grown by margin and radius) with the same start mask;
* where a refine's time goes on that region: setup, iterations and contours for both methods,
  and each row-span kernel of one iteration timed alone.

    python pipelines/benchmark_silhouettes.py --clip walk --frames 31 \
        --out out/benchmark/silhouettes.csv
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import functools
import math
import os
import statistics
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import cv2
import numba
import numpy as np
from skimage.segmentation import morphological_chan_vese

from humantrack._jit import tune_openmp
from humantrack.io.sequence import Sequence
from humantrack.jobs.studio import synthesize_default
from humantrack.pipeline.stages import sequence_backgrounds
from humantrack.silhouette import _levelset_kernels as _k
from humantrack.silhouette import _levelset_sparse as _sparse
from humantrack.silhouette import chain, levelset
from humantrack.silhouette.background import foreground
from humantrack.silhouette.chain import baseline_silhouette, level_set_feature, refine_by_region
from humantrack.silhouette.cleanup import cleanup
from humantrack.silhouette.config import LevelSetConfig, SilhouetteConfig
from humantrack.silhouette.floor_shadow import floor_shadow_test
from humantrack.silhouette.shadow import hsv_of, shadow_mask_hsv

STAGES = ("eq5", "eq6", "cleanup", "feature", "levelset", "final cleanup")
#: Every how many view-frames the per-iteration comparison with scikit-image runs (it takes
#: tens of milliseconds per iteration).
PER_ITERATION_EVERY = 4
#: The parts of a whole refine that :func:`breakdown` times.
PARTS = ("setup", "iterations", "contours")


@contextlib.contextmanager
def level_set_method(method: str) -> Iterator[None]:
    """Let ``refine_by_region`` run ``refine`` with ``method`` while the block runs."""
    original = chain.refine
    chain.refine = functools.partial(levelset.refine, method=method)
    try:
        yield
    finally:
        chain.refine = original


def person_crop(
    feature: np.ndarray, start: np.ndarray, lc: LevelSetConfig
) -> tuple[np.ndarray, np.ndarray]:
    """The feature (float64) and start mask on the region refine works in for the largest
    component group of ``start``: the group's box grown by margin + radius."""
    h, w = start.shape
    grow = lc.margin + lc.radius
    members, _, (r0, r1, c0, c1) = chain._groups(start, grow)[0]
    y0, x0 = max(r0 - grow, 0), max(c0 - grow, 0)
    region = (slice(y0, min(r1 + grow, h)), slice(x0, min(c1 + grow, w)))
    crop = np.ascontiguousarray(feature[region], dtype=np.float64)
    initial = np.zeros(crop.shape, dtype=bool)
    initial[r0 - y0 : r1 - y0, c0 - x0 : c1 - x0] = members
    return crop, initial


def per_iteration(feature: np.ndarray, start: np.ndarray, lc: LevelSetConfig) -> dict[str, float]:
    """Seconds per iteration of a whole refine call (both methods, the fastest of three runs) and
    of ``morphological_chan_vese`` (one run) on the person's region of one view-frame
    (:func:`person_crop`), and that region's pixel count."""
    crop, initial = person_crop(feature, start, lc)
    out = {"pixels": float(crop.size)}
    best = dict.fromkeys(levelset.METHODS, math.inf)
    for order in (1, -1, 1):  # the fastest of three runs each, in alternating order
        for method in levelset.METHODS[::order]:
            t = time.perf_counter()
            res = levelset.refine(crop, initial, lc, method=method)
            best[method] = min(best[method], (time.perf_counter() - t) / max(res.iterations, 1))
    out.update(best)
    n = lc.iterations
    t = time.perf_counter()
    morphological_chan_vese(crop, n, init_level_set=initial, smoothing=1)
    out["morphological_chan_vese"] = (time.perf_counter() - t) / n
    return out


def _timed(fn: Callable[..., object], *args: object) -> float:
    t = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t


def breakdown(feature: np.ndarray, start: np.ndarray, lc: LevelSetConfig) -> dict[str, float]:
    """Seconds of each part of refine on the person's region of one view-frame.

    ``spans ...``: each row-span kernel of one iteration, called alone on the state after 10
    iterations (their sum is one iteration); ``<method> setup / iterations / contours``: the
    kernel arguments, all iterations and the contours of a whole refine with that method.
    """
    crop, initial = person_crop(feature, start, lc)
    (r0, r1, c0, c1), active = levelset._window(initial, lc.margin, lc.radius)
    feat = np.ascontiguousarray(crop[r0:r1, c0:c1])
    far = levelset.reach(lc.band)
    out: dict[str, float] = {}
    for method, build, step in (
        ("spans", levelset._kernel_arguments, _k._iterate),
        ("lists", levelset._sparse_arguments, _sparse._sparse_iterate),
    ):
        inside = np.array(initial[r0:r1, c0:c1], order="C")
        t = time.perf_counter()
        args = build(feat, inside, lc, active, far)
        out[f"{method} setup"] = time.perf_counter() - t
        out[f"{method} iterations"] = _timed(step, *args, lc.iterations, levelset.PATIENCE, 0)
        out[f"{method} contours"] = _timed(levelset._contours, args[0], inside, 0, 0)
    inside = np.array(initial[r0:r1, c0:c1], order="C")
    args = levelset._kernel_arguments(feat, inside, lc, active, far)
    _k._iterate(*args, 10, 10**6, 0)
    (phi, inside, lo, hi, feat, sum_all, sum_in, count_in, force, curv, cols, stepped) = args[:12]
    foot, is_front, front_cols, front_count = args[12:16]
    rad, band, alpha, chan_vese, active, far, window = args[16:]
    lo1, hi1, lo2, hi2 = (np.empty_like(lo) for _ in range(4))
    w = phi.shape[1]
    out["spans grow"] = _timed(_k._grow, lo, hi, 1, w, lo1, hi1) + _timed(
        _k._grow, lo, hi, 2, w, lo2, hi2
    )
    out["spans integrals"] = _timed(_k._integrals, inside, feat, count_in, sum_in)
    out["spans band update"] = _timed(
        _k._band_update, phi, feat, sum_in, count_in, sum_all, rad, band, alpha, chan_vese,
        active, lo2, hi2, force, curv, cols, stepped,
    )  # fmt: skip
    new_phi = phi.copy()
    fr = (foot, is_front, front_cols, front_count)
    out["spans interface"] = _timed(_k._interface, stepped, far, new_phi, *fr, lo1, hi1)
    out["spans spread"] = _timed(_k._spread, new_phi, *fr, window)
    out["spans update inside"] = _timed(_k._update_inside, new_phi, inside.copy(), lo1, hi1)
    out["spans near columns"] = _timed(_k._near_columns, front_cols, front_count, window, lo, hi)
    out["front pixels"] = float(front_count.sum())
    return out


def measure(clip: str, n_frames: int) -> tuple[dict[str, float], int, dict[str, float]]:
    """Median seconds per view-frame of every stage (and of ``"baseline"``, ``"mog2"``,
    ``"levelset lists"`` and ``"levelset spans"``: the stage again with each method) over the
    clip's first ``n_frames`` frames, the first frame untimed
    (warm-up); the number of samples; and the median per-iteration seconds (and region size)
    of :func:`per_iteration`, with the parts of :func:`breakdown`."""
    (folder,) = synthesize_default(clips=[clip], record=False)
    seq = Sequence(folder)
    config = SilhouetteConfig()
    backgrounds = sequence_backgrounds(seq, config)
    mog2 = {cam: cv2.createBackgroundSubtractorMOG2(detectShadows=True) for cam in seq.camera_names}
    keys = (*STAGES, "baseline", "mog2", "levelset lists", "levelset spans")
    times: dict[str, list[float]] = {k: [] for k in keys}
    iteration_samples: list[dict[str, float]] = []
    pair: dict[str, float] = {}
    count = 0
    floor_test = floor_shadow_test(seq.cameras, config)
    names = seq.camera_names
    floor_times: list[float] = []
    for rep, frame in enumerate(seq.frames(0, n_frames)):
        first: dict[str, tuple[float, float, float]] = {}
        steps = []
        for cam in names:
            image, bg = frame.images[cam], backgrounds[cam]
            t0 = time.perf_counter()
            fg = foreground(image, bg.model, config.background.log10_delta_improved)
            t1 = time.perf_counter()
            hsv = hsv_of(image)
            shadow = shadow_mask_hsv(hsv, bg.mean_hsv, fg, config.shadow)
            first[cam] = (t0, t1, time.perf_counter())
            steps.append(chain.ShadowCandidates(image, bg, config, fg, shadow, hsv))
        # The floor test of shadows judges all views of the frame at once; its time is shared
        # out over the views.
        t0 = time.perf_counter()
        steps, _ = floor_test.apply(steps)
        if rep > 0:
            floor_times += [(time.perf_counter() - t0) / len(names)] * len(names)
        for cam, step in zip(names, steps, strict=True):
            image, bg = frame.images[cam], backgrounds[cam]
            fg, shadow = step.foreground, step.shadow
            t = [time.perf_counter()]
            start = cleanup(fg & ~shadow, config.cleanup)
            t.append(time.perf_counter())
            feature = level_set_feature(image, bg, config.levelset.feature)
            t.append(time.perf_counter())
            ls = refine_by_region(feature, start, config)
            t.append(time.perf_counter())
            cleanup(ls.mask, config.cleanup)
            t.append(time.perf_counter())
            baseline_silhouette(image, bg, config, 0, log10_delta=600.0)
            t.append(time.perf_counter())
            mog2[cam].apply(image)
            t.append(time.perf_counter())
            # Both level-set methods again, one after the other in alternating order (the one
            # run second finds the inputs in the cache).
            for method in levelset.METHODS[:: 1 if count % 2 else -1]:
                with level_set_method(method):
                    t0 = time.perf_counter()
                    again = refine_by_region(feature, start, config)
                    pair[method] = time.perf_counter() - t0
                if not np.array_equal(again.mask, ls.mask):
                    raise AssertionError("the two level-set methods disagree")  # they must not
            if rep == 0:
                if start.any():
                    breakdown(feature, start, config.levelset)  # loads every kernel
                continue  # warm-up frame
            t0, t1, t2 = first[cam]  # eq. 5 and eq. 6; the floor test is counted apart
            spans = [t1 - t0, t2 - t1] + [b - a for a, b in zip(t[:-1], t[1:], strict=True)]
            for key, span in zip(keys[:-2], spans, strict=True):
                times[key].append(span)
            for method in levelset.METHODS:
                times[f"levelset {method}"].append(pair[method])
            if count % PER_ITERATION_EVERY == 0 and start.any():
                sample = per_iteration(feature, start, config.levelset)
                sample.update(breakdown(feature, start, config.levelset))
                iteration_samples.append(sample)
            count += 1
    med = {k: statistics.median(v) for k, v in times.items()}
    med["floor test"] = statistics.median(floor_times)
    med["improved chain"] = sum(med[k] for k in STAGES) + med["floor test"]
    per_it = {k: statistics.median(s[k] for s in iteration_samples) for k in iteration_samples[0]}
    return med, len(times["eq5"]), per_it


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clip", default="walk")
    parser.add_argument("--frames", type=int, default=40, help="frames timed (default: 40)")
    parser.add_argument("--out", type=Path, help="CSV of the per-stage medians")
    args = parser.parse_args()
    med, samples, per_it = measure(args.clip, args.frames)
    print(
        f"{os.cpu_count()} cores, numba threads {numba.get_num_threads()}, OpenCV threads "
        f"{cv2.getNumThreads()}; load average {os.getloadavg()[0]:.2f}; clip {args.clip}, "
        f"{samples} view-frames, 656 x 490, medians:"
    )
    for k in (*STAGES[:2], "floor test", *STAGES[2:]):
        print(f"  {k:<14} {1e3 * med[k]:6.2f} ms")
    chain_s = med["improved chain"]
    print(
        f"  improved chain {1e3 * chain_s:6.2f} ms per view-frame = "
        f"{1 / chain_s:5.1f} view-frames/s"
    )
    base = med["baseline"]
    print(f"  baseline       {1e3 * base:6.2f} ms = {1 / base:5.1f} view-frames/s")
    mog2 = med["mog2"]
    print(
        f"  MOG2 (shadows) {1e3 * mog2:6.2f} ms = {1 / mog2:5.1f} view-frames/s; improved chain "
        f"at {mog2 / chain_s:.2f}x MOG2's rate"
    )
    old, new = med["levelset spans"], med["levelset lists"]
    print(
        f"  level set again, methods in alternating order: row spans {1e3 * old:.2f} ms, "
        f"pixel lists {1e3 * new:.2f} ms per view-frame ({old / new:.2f}x)"
    )
    sk = per_it["morphological_chan_vese"]
    print(
        f"  per iteration on the person's region ({per_it['pixels']:.0f} px, median of "
        f"{1 + (samples - 1) // PER_ITERATION_EVERY} view-frames): pixel lists "
        f"{1e6 * per_it['lists']:.0f} us, row spans {1e6 * per_it['spans']:.0f} us, "
        f"morphological_chan_vese {1e6 * sk:.0f} us; lists {sk / per_it['lists']:.1f}x and "
        f"spans {sk / per_it['spans']:.1f}x faster than morphological_chan_vese"
    )
    print(
        f"  parts of refine on that region, ms (front {per_it['front pixels']:.0f} px after 10 "
        "iterations):"
    )
    for method in levelset.METHODS:
        parts = ", ".join(
            f"{part} {1e3 * per_it[f'{method} {part}']:.2f}"
            for part in ("setup", "iterations", "contours")
        )
        print(f"    {method}: {parts}")
    kernels = [k for k in per_it if k.startswith("spans ") and k.split(" ", 1)[1] not in PARTS]
    print(
        "    one row-span iteration, us: "
        + ", ".join(f"{k[6:]} {1e6 * per_it[k]:.0f}" for k in kernels)
        + f"; sum {1e6 * sum(per_it[k] for k in kernels):.0f}"
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with args.out.open("w", newline="", encoding="utf-8") as f:
            out = csv.writer(f)
            out.writerow(["stage", "median_ms", "view_frames_per_s", "samples"])
            for key, value in med.items():
                out.writerow([key, f"{1e3 * value:.3f}", f"{1 / value:.1f}", samples])
            for key in (*levelset.METHODS, "morphological_chan_vese"):
                out.writerow([f"per iteration {key}", f"{1e3 * per_it[key]:.4f}", "", ""])
            for key, value in per_it.items():
                if key.startswith(levelset.METHODS):
                    out.writerow([f"person region {key}", f"{1e3 * value:.4f}", "", ""])
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
