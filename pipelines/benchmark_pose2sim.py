"""Speed and agreement on a real capture: the Pose2Sim demo trial, converted and tracked.

    python pipelines/benchmark_pose2sim.py POSE2SIM_SESSION [--trial balancing]
        [--other-trials static] [--out out/benchmark-pose2sim] [--frames N]
        [--set KEY=VALUE ...]

``POSE2SIM_SESSION`` is the Pose2Sim demonstration session (Pagnon, Domalain and Reveret,
"Pose2Sim: An open-source Python package for multiview markerless kinematics", JOSS 2022):
``calibration/`` and one folder per trial with ``videos/`` and ``pose-3d/``. The script

1. converts the trial into a sequence folder (``humantrack convert``; timed on its own, it is
   not part of tracking);
2. runs the whole ``humantrack track`` job on it at the configured working size
   (``run.working_size``), from the automatic start, without a recording: the backgrounds,
   the start, decoding, silhouettes, the person region, the tracker and the tables are all in
   the time; it prints every step's seconds and share and the frames per second of the job;
3. compares the run with Pose2Sim's own triangulated keypoints (``humantrack evaluate RUN
   --reference TRIAL``): per marker, raw and with each marker's constant offset removed, and
   the worst frame. Pose2Sim's keypoints are a peer's estimate, not ground truth.

Everything printed is measured by this run; nothing is stored from earlier runs.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from humantrack.config import load_config, parse_override
from humantrack.io.convert import convert
from humantrack.jobs.reference import compare_with_reference
from humantrack.jobs.track import run_track


def _args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("session", type=Path, help="the Pose2Sim session folder")
    p.add_argument("--trial", default="balancing", help="trial folder in the session")
    p.add_argument("--out", type=Path, default=Path("out/benchmark-pose2sim"))
    p.add_argument("--frames", type=int, default=0, help="track only the first N (0: all)")
    p.add_argument(
        "--other-trials",
        default="",
        help="comma-separated trial folders of the same session whose frames help the "
        "background (silhouette.background.other_trials), e.g. static",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a track setting, as humantrack track --set",
    )
    return p.parse_args()


def _table(rows: list[tuple[str, float]], total: float, frames: int) -> str:
    lines = [f"{'step':<28} {'seconds':>9} {'share':>7} {'ms/frame':>9}"]
    for name, sec in rows:
        lines.append(
            f"{name:<28} {sec:>9.2f} {100.0 * sec / total:>6.1f}% {1000.0 * sec / frames:>9.1f}"
        )
    lines.append(
        f"{'whole track job':<28} {total:>9.2f} {100.0:>6.1f}% {1000 * total / frames:>9.1f}"
    )
    return "\n".join(lines)


def main() -> int:
    args = _args()
    trial = args.session / args.trial
    args.out.mkdir(parents=True, exist_ok=True)
    overrides = [parse_override("output.record=false"), parse_override("run.start=auto")]
    if args.frames:
        overrides.append(parse_override(f"run.max_frames={args.frames}"))
    others = [t for t in args.other_trials.split(",") if t]
    if others:
        listed = ", ".join(f'"../{t}"' for t in others)
        overrides.append(parse_override(f"silhouette.background.other_trials=[{listed}]"))
    overrides += [parse_override(s) for s in args.set]
    config = load_config(None, overrides)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")

    t0 = time.perf_counter()
    seq = convert(trial, args.out / "sequence", force=True)
    print(f"convert: {time.perf_counter() - t0:.1f} s ({seq.n_frames} frames x {len(seq.cameras)})")
    for other in others:
        convert(args.session / other, args.out / other, force=True)

    result = run_track(args.out / "sequence", args.out / "run", config, force=True, console=False)
    sizes = result.stage_seconds
    frames = result.frames - result.start
    rows = [(k, v) for k, v in sizes.items()]
    accounted = sum(v for _, v in rows)
    rows.append(("rest (opening, finishing)", max(result.seconds - accounted, 0.0)))
    print(
        f"\ntrack: {frames} frames, working size {config.run.working_size} px longest side, "
        f"{config.tracker.apf.layers} layers x {config.tracker.apf.particles} particles, "
        f"tracker scale 1/{config.tracker.scale}"
    )
    print(_table(rows, result.seconds, frames))
    print(f"frames/s of the whole job: {frames / result.seconds:.2f}")
    per_frame = sum(v for k, v in sizes.items() if k not in ("backgrounds", "start"))
    print(f"frames/s of the per-frame steps alone: {frames / per_frame:.2f}")
    print(f"load average at the end: {os.getloadavg()[0]:.1f}")

    print("\nagreement with Pose2Sim's keypoints (a peer's estimate, not ground truth):")
    comparison = compare_with_reference(args.out / "run", trial)
    print(comparison.summary)
    frames_table = comparison.frames
    for column in ("raw_mm", "offset_removed_mm"):
        worst = frames_table.loc[frames_table[column].idxmax()]
        print(f"worst frame ({column}): frame {int(worst['frame'])}, {worst[column]:.1f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
