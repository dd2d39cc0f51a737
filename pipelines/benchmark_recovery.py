"""Recovery from a lost track, measured in the studio.

A studio clip on the default rig (``--frames`` frames, cached under ``--studio``) is tracked
from its first ground-truth state three times, each with lost-track detection and the restart
``humantrack track`` uses (:func:`humantrack.jobs.start.lost_track_restart` called by
:class:`humantrack.pipeline.stages.TrackerStage`; ``tracker.lost_cost``, ``lost_explained``,
``lost_frames`` at their defaults):

* ``normal``: the clip as it is; its mean error is the clip's normal error;
* ``blank``: every view's silhouette emptied for ``--blank`` frames from frame ``--at``;
* ``jump``: frames ``--at`` .. ``--at + --skip - 1`` cut out, so that the person is suddenly
  where they were ``--skip`` frames later. Each frame keeps its own ground truth, so the truth
  stays right; the jump's length is printed.

The track has recovered at the first frame after the disturbance from which the mean error over
``--window`` frames is within ``--within`` (1.25) times the normal error. Prints the frames to
recover, the errors before, during and after, and the frames marked lost and restarted; writes
``errors.csv`` (every frame of every run) into ``--out``.

    python pipelines/benchmark_recovery.py --out out/recovery
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack._jit import tune_openmp
from humantrack.body.kinematics import markers
from humantrack.config import RunSettings, TrackConfig
from humantrack.fileio import atomic_write_text
from humantrack.io.sequence import Sequence
from humantrack.jobs.start import lost_track_restart
from humantrack.jobs.studio import synthesize_default
from humantrack.metrics import pose_error_3d
from humantrack.pipeline.runner import FramePacket
from humantrack.pipeline.stages import TrackerStage
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.tracker import BodyTracker, TrackerConfig

try:  # run as a script: pipelines/ is on the path
    from start_common import full_silhouettes
except ImportError:  # imported as pipelines.benchmark_recovery
    from pipelines.start_common import full_silhouettes


def track_with_restarts(seq, frames, sils, truth_state, config: TrackConfig) -> pd.DataFrame:
    """Track the masks ``sils`` (T, K full size) of the sequence frames ``frames`` (T,), with
    restarts; one row per frame: error, cost, explained, lost, restarted."""
    shape = seq.ground_truth_shape()
    tracker = BodyTracker(
        shape, seq.cameras, config.tracker, np.random.default_rng(config.run.seed)
    )
    tracker.initialise(truth_state)
    stage = TrackerStage(
        tracker, seq.camera_names, "improved", on_lost=lost_track_restart(seq, tracker, config)
    )
    truth = seq.ground_truth_joints()[1]
    rows = []
    for t, (frame, masks) in enumerate(zip(frames, sils, strict=True)):
        views = zip(seq.camera_names, masks, strict=True)
        packet = FramePacket(t, data={"silhouettes": {c: {"improved": m} for c, m in views}})
        stage.process(packet)
        est = packet.data["estimate"]
        error = pose_error_3d(markers(est.state[None], shape), truth[frame][None])[0]
        rows.append(
            {
                "frame": t,
                "sequence_frame": int(frame),
                "error_mm": float(error),
                "cost": est.cost,
                "explained": est.explained_share,
                "lost": bool(est.lost),
                "restarted": bool(packet.data["restarted"]),
            }
        )
    return pd.DataFrame(rows)


def frames_to_recover(errors: np.ndarray, after: int, bound: float, window: int) -> int | None:
    """Frames from ``after`` to the first frame whose next ``window`` errors average at most
    ``bound`` (None: not within the run)."""
    for f in range(after, len(errors) - window + 1):
        if errors[f : f + window].mean() <= bound:
            return f - after
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/recovery"))
    parser.add_argument("--studio", type=Path, default=Path("out/recovery/studio"))
    parser.add_argument("--clip", default="walk")
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--at", type=int, default=30, help="first disturbed frame")
    parser.add_argument("--blank", type=int, default=10, help="frames blanked")
    parser.add_argument("--skip", type=int, default=40, help="frames cut out for the jump")
    parser.add_argument("--window", type=int, default=5)
    parser.add_argument("--within", type=float, default=1.25)
    parser.add_argument("--layers", type=int, default=5)
    parser.add_argument("--particles", type=int, default=200)
    parser.add_argument("--scale", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--runs", nargs="+", default=["normal", "blank", "jump"])
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    folder = synthesize_default(
        args.studio, clips=[args.clip], max_frames=args.frames, record=False
    )[0]
    seq = Sequence(folder)
    sils = full_silhouettes(seq, args.frames)
    truth_states = seq.ground_truth_states()[1]
    tracker = TrackerConfig(
        apf=APFConfig(layers=args.layers, particles=args.particles),
        scale=args.scale,
        fusion="equal",
    )
    config = TrackConfig(run=RunSettings(seed=args.seed), tracker=tracker)
    n = len(sils)
    blank = [[np.zeros_like(m) for m in sils[0]]] * args.blank
    plans = {
        "normal": (list(range(n)), sils, None),
        "blank": (
            list(range(n)),
            sils[: args.at] + blank + sils[args.at + args.blank :],
            args.at + args.blank,
        ),
        "jump": (
            list(range(args.at)) + list(range(args.at + args.skip, n)),
            sils[: args.at] + sils[args.at + args.skip :],
            args.at,
        ),
    }
    jump = np.linalg.norm(truth_states[args.at + args.skip, :3] - truth_states[args.at - 1, :3])
    print(f"jump: the pelvis moves {jump:.0f} mm from frame {args.at - 1} to the next one")
    tables, normal = [], None
    for run in args.runs:
        frames, masks, resume = plans[run]
        table = track_with_restarts(seq, frames, masks, truth_states[0], config)
        table.insert(0, "run", run)
        tables.append(table)
        errors = table.error_mm.to_numpy()
        if run == "normal":
            normal = float(errors.mean())
        lost = table.frame[table.lost].tolist()
        restarted = table.frame[table.restarted].tolist()
        line = f"{run}: mean {errors.mean():.1f} mm over {len(errors)} frames; lost {lost}; "
        line += f"restarted {restarted}"
        if resume is not None and normal is not None:
            bound = args.within * normal
            k = frames_to_recover(errors, resume, bound, args.window)
            before = errors[: args.at].mean()
            during = errors[args.at : resume].mean() if resume > args.at else float("nan")
            after = errors[resume + (k or 0) :].mean() if k is not None else float("nan")
            line += (
                f"; before {before:.1f} mm, disturbed {during:.1f} mm; back within "
                f"{args.within} x {normal:.1f} = {bound:.1f} mm ({args.window}-frame mean) "
                + (f"after {k} frames, then {after:.1f} mm" if k is not None else "never")
            )
        print(line, flush=True)
        args.out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out / "errors.csv", pd.concat(tables).to_csv(index=False))
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
