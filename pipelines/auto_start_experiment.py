"""Automatic start against ground-truth start on the studio clips.

For every clip and seed, the first ``--frames`` frames are tracked three ways with the improved
silhouettes and equal fusion (the paper's method 2, 5 layers x 200 particles, scale 4 by
default), all with the first-frame radius fit:

* ``truth``: started at the first frame's ground-truth state
  (:func:`humantrack.jobs.experiment.track_clip`);
* ``auto``: started at :func:`humantrack.tracking.auto_start.auto_start` with the sequence's
  body shape (lengths from the mocap, as for a measured subject);
* ``auto_default_shape``: the same without any ground truth: the default body scaled to the
  visual hull's height (:func:`~humantrack.tracking.auto_start.default_shape`).

The 3-D error is HumanEva's mean marker distance (mm). Prints a table (error of the start, at
the last frame and mean over the frames, means over seeds) and writes ``errors.csv`` (every
frame of every run), ``starts.csv`` (what the automatic start found) and ``summary.csv`` into
``--out``.

    python pipelines/auto_start_experiment.py --out out/auto_start --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack._jit import tune_openmp
from humantrack.body.kinematics import markers
from humantrack.fileio import atomic_write_text
from humantrack.io.sequence import Sequence
from humantrack.jobs.experiment import clip_silhouettes, track_clip
from humantrack.jobs.studio import synthesize_default
from humantrack.metrics import pose_error_3d
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.auto_start import auto_start, default_shape
from humantrack.tracking.tracker import BodyTracker, TrackerConfig

MODES = ("truth", "auto", "auto_default_shape")


def track_auto(seq, sils, seed, apf, scale, default_body):
    """Track from the automatic start; returns errors (T,) and one row describing the start."""
    truth_state = seq.ground_truth_states()[1][0]
    truth_joints = seq.ground_truth_joints()[1]
    first = sils["improved_first"][0]
    t0 = time.perf_counter()
    found = auto_start(
        None if default_body else seq.ground_truth_shape(),
        seq.cameras,
        first,
        scale=scale,
        rng=np.random.default_rng([seed, 1]),
    )
    seconds = time.perf_counter() - t0
    shape = default_shape(found.stature) if default_body else seq.ground_truth_shape()
    config = TrackerConfig(apf=apf, scale=scale, fusion="equal")
    tracker = BodyTracker(shape, seq.cameras, config, np.random.default_rng(seed))
    tracker.initialise(found.state)
    states = []
    for t, frame in enumerate(sils["improved"]):
        states.append(tracker.step(first if t == 0 else frame).state)
    states = np.stack(states)
    errors = pose_error_3d(markers(states, shape), truth_joints[: len(states)])
    start_error = pose_error_3d(markers(found.state[None], shape), truth_joints[:1])[0]
    yaw_diff = (found.state[3] - truth_state[3] + np.pi) % (2 * np.pi) - np.pi
    row = {
        "position_error_mm": float(np.linalg.norm(found.state[:3] - truth_state[:3])),
        "yaw_error_deg": float(np.rad2deg(abs(yaw_diff))),
        "start_error_mm": float(start_error),
        "stature_mm": found.stature,
        "search_pose": found.search_best,
        "seconds": seconds,
    }
    return errors, row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/auto_start"))
    parser.add_argument("--clips", nargs="+", default=["jog", "walk", "balance"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--frames", type=int, default=31, help="frames 0..N-1 (default 31)")
    parser.add_argument("--layers", type=int, default=5)
    parser.add_argument("--particles", type=int, default=200)
    parser.add_argument("--scale", type=int, default=4)
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    args = parser.parse_args(argv)
    apf = APFConfig(layers=args.layers, particles=args.particles)
    folders = synthesize_default(None, clips=args.clips, record=False)
    rows, starts = [], []
    for clip, folder in zip(args.clips, folders, strict=True):
        seq = Sequence(folder)
        sils = clip_silhouettes(seq, SilhouetteConfig(), args.scale, stop=args.frames)
        for seed in args.seeds:
            for mode in args.modes:
                if mode == "truth":
                    _, errors = track_clip(
                        seq, sils["improved"], "equal", seed, apf, args.scale, None,
                        sils["improved_first"][0],
                    )  # fmt: skip
                    start = {}
                else:
                    errors, start = track_auto(
                        seq, sils, seed, apf, args.scale, mode == "auto_default_shape"
                    )
                    starts.append({"clip": clip, "seed": seed, "mode": mode, **start})
                rows += [
                    {"clip": clip, "mode": mode, "seed": seed, "frame": t, "error_mm": float(e)}
                    for t, e in enumerate(errors)
                ]
                print(
                    f"{clip} seed {seed} {mode}: frame {len(errors) - 1} {errors[-1]:.1f} mm, "
                    f"mean {errors.mean():.1f} mm"
                    + (f" (start {start['start_error_mm']:.1f} mm)" if start else ""),
                    flush=True,
                )
        args.out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out / "errors.csv", pd.DataFrame(rows).to_csv(index=False))
        atomic_write_text(args.out / "starts.csv", pd.DataFrame(starts).to_csv(index=False))
    errors = pd.DataFrame(rows)
    last = errors.frame.max()
    per_run = errors.groupby(["clip", "mode", "seed"]).agg(
        start_mm=("error_mm", "first"),
        last_mm=("error_mm", "last"),
        mean_mm=("error_mm", "mean"),
    )
    summary = per_run.groupby(["clip", "mode"]).agg(["mean", "std"])
    summary.columns = [f"{a}_{b}" for a, b in summary.columns]
    summary = summary.reset_index()
    atomic_write_text(args.out / "summary.csv", summary.to_csv(index=False, float_format="%.2f"))
    print(
        f"\n| clip | start | frame 0 (mm) | frame {last} (mm) | mean 0-{last} (mm) |\n"
        "|---|---|---|---|---|"
    )
    for _, r in summary.iterrows():
        print(
            f"| {r['clip']} | {r['mode']} | {r.start_mm_mean:.1f} +- {r.start_mm_std:.1f} | "
            f"{r.last_mm_mean:.1f} +- {r.last_mm_std:.1f} | "
            f"{r.mean_mm_mean:.1f} +- {r.mean_mm_std:.1f} |"
        )
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
