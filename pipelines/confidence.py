"""The per-frame confidence (``cost``, ``explained``) of tracked and of wrong states on the studio.

For every clip, the first ``--frames`` frames are rendered into ``--studio`` (the default S2-like
studio, sensor seed 0) and tracked from the first frame's ground truth with the improved
silhouettes and equal fusion (the paper's method 2; ``--layers`` x ``--particles``, scale 4, the
radius fit on frame 0). Every frame gives the estimate's 3-D error (HumanEva's mean marker
distance) and its confidence, computed as ``humantrack track`` writes it
(:attr:`~humantrack.tracking.tracker.FrameEstimate.cost`, equal fusion of the views' costs, and
:attr:`~humantrack.tracking.tracker.FrameEstimate.explained_share`).

Then, on every frame, states known to be wrong are scored the same way, with the body the track
used: the ground-truth state moved along x by ``--shifts`` mm, and turned by 180 degrees about
the vertical (the front-back confusion of silhouettes). That maps how far off a state is to
what its confidence says, which a lost track is.

Writes ``frames.csv`` (one row per clip, frame and state) and ``summary.csv`` (per clip and
kind of state: the 3-D error and the confidence's median and extremes) into ``--out``, and
prints the summary.

    python pipelines/confidence.py --out out/confidence --studio out/confidence/studio
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack._jit import tune_openmp
from humantrack.body.kinematics import markers
from humantrack.body.layout import dof_index
from humantrack.io.sequence import Sequence
from humantrack.jobs.experiment import clip_silhouettes
from humantrack.jobs.studio import synthesize_default
from humantrack.metrics import pose_error_3d
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.tracker import BodyTracker, FrameEstimate, TrackerConfig


def _confidence(tracker: BodyTracker, state: np.ndarray) -> tuple[float, float]:
    """Cost and explained share of one state on the tracker's current frame."""
    model = tracker.model
    est = FrameEstimate(
        state,
        model.view_costs(state[None])[0],
        tracker.theta,
        None,
        model.explained(state[None])[0],
    )
    return est.cost, est.explained_share


def measure_clip(seq: Sequence, frames: int, apf: APFConfig, shifts, seed: int) -> pd.DataFrame:
    sils = clip_silhouettes(seq, SilhouetteConfig(), 4, stop=frames)
    truth_states = seq.ground_truth_states()[1]
    truth_joints = seq.ground_truth_joints()[1]
    tracker = BodyTracker(
        seq.ground_truth_shape(), seq.cameras, TrackerConfig(apf=apf), np.random.default_rng(seed)
    )
    tracker.initialise(truth_states[0])
    tracker.fit_body(sils["improved_first"][0])
    rows = []
    yaw = dof_index("root_yaw")
    for t in range(frames):
        est = tracker.step(sils["improved"][t])
        shape = tracker.shape
        error = pose_error_3d(markers(est.state[None], shape), truth_joints[t : t + 1])[0]
        rows.append(("tracked", 0.0, t, error, est.cost, est.explained_share))
        wrong = []
        for shift in shifts:
            state = truth_states[t].copy()
            state[0] += shift
            wrong.append((f"shifted {shift:.0f} mm", float(shift), state))
        turned = truth_states[t].copy()
        turned[yaw] = (turned[yaw] + 2 * np.pi) % (2 * np.pi) - np.pi  # + pi, wrapped
        wrong.append(("turned 180 deg", 0.0, turned))
        for kind, shift, state in wrong:
            e = pose_error_3d(markers(state[None], shape), truth_joints[t : t + 1])[0]
            rows.append((kind, shift, t, e, *_confidence(tracker, state)))
    table = pd.DataFrame(rows, columns=["state", "shift_mm", "frame", "error_3d_mm", "cost",
                                        "explained"])  # fmt: skip
    return table


def summarise(table: pd.DataFrame) -> pd.DataFrame:
    groups = table.groupby(["clip", "state"], sort=False)
    return groups.agg(
        frames=("frame", "size"),
        error_median=("error_3d_mm", "median"),
        error_max=("error_3d_mm", "max"),
        cost_min=("cost", "min"),
        cost_median=("cost", "median"),
        cost_max=("cost", "max"),
        explained_min=("explained", "min"),
        explained_median=("explained", "median"),
        explained_max=("explained", "max"),
    ).reset_index()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/confidence"))
    parser.add_argument("--studio", type=Path, default=None, help="studio folder (default cache)")
    parser.add_argument("--clips", nargs="+", default=["walk", "jog", "balance"])
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--layers", type=int, default=5)
    parser.add_argument("--particles", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--shifts", type=float, nargs="+", default=[100.0, 200.0, 400.0])
    args = parser.parse_args()
    tune_openmp()
    apf = APFConfig(layers=args.layers, particles=args.particles)
    folders = synthesize_default(
        args.studio, clips=args.clips, max_frames=args.frames, record=False
    )
    tables = []
    for clip, folder in zip(args.clips, folders, strict=True):
        table = measure_clip(Sequence(folder), args.frames, apf, args.shifts, args.seed)
        table.insert(0, "clip", clip)
        tables.append(table)
        print(f"{clip}: done", flush=True)
    table = pd.concat(tables, ignore_index=True)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "frames.csv", index=False, float_format="%.4f")
    summary = summarise(table)
    summary.to_csv(args.out / "summary.csv", index=False, float_format="%.4f")
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(summary.round(3).to_string(index=False))


if __name__ == "__main__":
    main()
