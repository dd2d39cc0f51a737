"""Benchmark the silhouette chain per stage at 656 x 490 on this machine.

Times each stage of the improved chain (eq. 5, eq. 6, component cleanup, level-set feature,
level set) and the baseline on frames of a studio clip (rendered or taken from the cache), after
a warm-up, prints median milliseconds per view-frame and view-frames per second and, with
``--out``, writes the same medians as a CSV (stage, median_ms, view_frames_per_s, samples).

    python pipelines/benchmark_silhouettes.py --clip walk --frames 40 \
        --out out/benchmark/silhouettes.csv
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import time
from pathlib import Path

import numba

from humantrack._jit import tune_openmp
from humantrack.io.sequence import Sequence
from humantrack.jobs.studio import synthesize_default
from humantrack.pipeline.stages import sequence_backgrounds
from humantrack.silhouette.background import foreground
from humantrack.silhouette.chain import baseline_silhouette, level_set_feature, refine_by_region
from humantrack.silhouette.cleanup import cleanup
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.shadow import hsv_of, shadow_mask_hsv

STAGES = ("eq5", "eq6", "cleanup", "feature", "levelset", "final cleanup")


def measure(clip: str, n_frames: int) -> tuple[dict[str, float], int]:
    """Median seconds per view-frame of every stage (and ``"baseline"``) over the clip's first
    ``n_frames`` frames, the first frame untimed (warm-up); and the number of samples."""
    (folder,) = synthesize_default(clips=[clip], record=False)
    seq = Sequence(folder)
    config = SilhouetteConfig()
    backgrounds = sequence_backgrounds(seq, config)
    times: dict[str, list[float]] = {k: [] for k in (*STAGES, "baseline")}
    for rep, frame in enumerate(seq.frames(0, n_frames)):
        for cam in seq.camera_names:
            image, bg = frame.images[cam], backgrounds[cam]
            t = [time.perf_counter()]
            fg = foreground(image, bg.model, config.background.log10_delta_improved)
            t.append(time.perf_counter())
            shadow = shadow_mask_hsv(hsv_of(image), bg.mean_hsv, fg, config.shadow)
            t.append(time.perf_counter())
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
            if rep == 0:
                continue  # warm-up frame
            for k, key in enumerate(times):
                times[key].append(t[k + 1] - t[k])
    med = {k: statistics.median(v) for k, v in times.items()}
    med["improved chain"] = sum(med[k] for k in STAGES)
    return med, len(times["eq5"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clip", default="walk")
    parser.add_argument("--frames", type=int, default=40, help="frames timed (default: 40)")
    parser.add_argument("--out", type=Path, help="CSV of the per-stage medians")
    args = parser.parse_args()
    med, samples = measure(args.clip, args.frames)
    print(
        f"{os.cpu_count()} cores, numba threads {numba.get_num_threads()}; clip {args.clip}, "
        f"{samples} view-frames, 656 x 490, medians:"
    )
    for k in STAGES:
        print(f"  {k:<14} {1e3 * med[k]:6.2f} ms")
    chain = med["improved chain"]
    print(f"  improved chain {1e3 * chain:6.2f} ms per view-frame = {1 / chain:5.1f} view-frames/s")
    base = med["baseline"]
    print(f"  baseline       {1e3 * base:6.2f} ms = {1 / base:5.1f} view-frames/s")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with args.out.open("w", newline="", encoding="utf-8") as f:
            out = csv.writer(f)
            out.writerow(["stage", "median_ms", "view_frames_per_s", "samples"])
            for key, value in med.items():
                out.writerow([key, f"{1e3 * value:.3f}", f"{1 / value:.1f}", samples])
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
