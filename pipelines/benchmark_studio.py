"""Benchmark the synthetic studio: view-frames per second at 656 x 490 on this machine.

Renders frames of a bundled clip in every camera of the default rig after a warm-up (Numba
compilation and the static room excluded), repeats the measurement, and prints the median time
per view-frame split into ray casting (person and shadow), the sensor (mosaic, noise,
demosaicing) and encoding (MJPG frame and two PNG masks), then writes the figures as CSV.

    python pipelines/benchmark_studio.py --clip jog --frames 40 --csv out/bench_studio.csv
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numba
import numpy as np

from humantrack._jit import tune_openmp
from humantrack.camera import humaneva_like_rig
from humantrack.datasets import cmu_clip_paths
from humantrack.io.acclaim import load_cmu_clip
from humantrack.io.placement import place_in_capture_area
from humantrack.io.retarget import estimate_stature
from humantrack.render.studio import StudioConfig, StudioRenderer
from humantrack.render.studio.person import person_capsules
from humantrack.render.studio.sensor import VideoWriter, expose


def measure(clip: str, frames: int, seed: int) -> dict[str, float]:
    """One timed pass over ``frames`` frames x 4 views; seconds per stage."""
    mocap = place_in_capture_area(load_cmu_clip(*cmu_clip_paths(clip)))
    caps, mats = person_capsules(mocap, estimate_stature(mocap))
    cameras = humaneva_like_rig()
    config = StudioConfig()
    renderer = StudioRenderer(cameras, config)
    rng = np.random.default_rng(seed)
    for cam in cameras:  # warm-up: static room and compilation, not timed
        expose(renderer.render_view(cam, caps[0], mats).radiance, 1.0, config.sensor, rng)
    times = {"render": 0.0, "sensor": 0.0, "encode": 0.0}
    with tempfile.TemporaryDirectory() as tmp:
        writers = [
            VideoWriter(Path(tmp) / f"{c.name}.avi", 60.0, c.size, "MJPG", config.sensor.quality)
            for c in cameras
        ]
        step = max(len(caps) // frames, 1)
        for t in range(0, step * frames, step):
            for cam, writer in zip(cameras, writers, strict=True):
                t0 = time.perf_counter()
                view = renderer.render_view(cam, caps[t % len(caps)], mats)
                t1 = time.perf_counter()
                image = expose(view.radiance, 1.0, config.sensor, rng)
                t2 = time.perf_counter()
                writer.write(image)
                cv2.imwrite(os.path.join(tmp, "m.png"), view.person.astype(np.uint8) * 255)
                cv2.imwrite(os.path.join(tmp, "s.png"), view.shadow.astype(np.uint8) * 255)
                t3 = time.perf_counter()
                times["render"] += t1 - t0
                times["sensor"] += t2 - t1
                times["encode"] += t3 - t2
        for w in writers:
            w.close()
    n = frames * len(cameras)
    return {k: v / n for k, v in times.items()} | {"view_frames": float(n)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clip", default="jog", help="bundled clip (default: jog)")
    parser.add_argument("--frames", type=int, default=40, help="frames per repeat (default: 40)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats (default: 3)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--csv", type=Path, default=None, help="also write the figures here")
    args = parser.parse_args()

    runs = [measure(args.clip, args.frames, args.seed) for _ in range(args.repeats)]
    med = {k: statistics.median(r[k] for r in runs) for k in ("render", "sensor", "encode")}
    total = sum(med.values())
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"numba threads {numba.get_num_threads()}"
    )
    print(
        f"studio, clip {args.clip}, 656 x 490, {args.frames} frames x 4 views, "
        f"median of {args.repeats}:"
    )
    for k, v in med.items():
        print(f"  {k:<7} {1e3 * v:6.1f} ms per view-frame")
    print(f"  total   {1e3 * total:6.1f} ms per view-frame = {1.0 / total:5.1f} view-frames/s")
    if args.csv:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["stage", "ms_per_view_frame"])
            for k, v in med.items():
                w.writerow([k, f"{1e3 * v:.2f}"])
            w.writerow(["total", f"{1e3 * total:.2f}"])
            w.writerow(["view_frames_per_s", f"{1.0 / total:.2f}"])
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
