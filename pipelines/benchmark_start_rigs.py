"""The automatic start on rigs that are not the default ring, against the start from the truth.

Every rig of :data:`humantrack.camera.rig.BENCHMARK_RIGS` (3 cameras; uneven heights; one
strongly distorted lens; a camera aimed off the centre, so that the person is near the edge of
its view; ``--rigs ring`` adds the default ring) films the first ``--frames`` frames of a
studio clip (cached under ``--studio``; ``--calibrations DIR`` also writes each rig as a
calibration TOML, which ``humantrack synth --calibration`` films). Each start but ``auto_fit``
is a run of ``humantrack track`` itself (:func:`humantrack.jobs.track.run_track`, run folders
under ``--out``/runs/seed<S>/): its silhouettes (the improved chain with the sequence's own
parameters and the floor test of shadows), its person region and views' agreement, its
lost-track restart and its tracker, by default method 4 (view adaptive fusion, the motion
prior, the refinement; ``--method`` for another, ``--set KEY=VALUE`` for any setting), with
``--layers`` x ``--particles`` at 1/``--scale``, ``--seed`` and ``--frames`` as its command
line sets them:

* ``truth`` (unless ``--no-truth``): ``run.start = "truth"``, frame 0's ground-truth state,
  with the sequence's body;
* ``auto``: ``run.start = "auto"`` as a lab without motion capture runs it: the sequence
  without ``groundtruth/shape.toml`` (linked under ``--out``/sequences/) and
  ``subject.height_mm`` set (``--height``, default the sequence body's standing height rounded
  to 10 mm, as a tape measure gives it), so a body of Winter's proportions at that height;
  the facing decided from the hull's motion over frames 0, 3, ..., 12;
* ``auto_hull`` (with ``--hull``): the same without the height, the body sized by the hull;
* ``auto_shape`` (with ``--shape``): ``run.start = "auto"`` with the sequence's body, as for a
  measured subject (what the start itself costs, apart from the default body's proportions);
* ``auto_fit`` (with ``--fit-lengths``, in process: track does not run it; the same
  silhouettes and tracker, without the person region and the restart): the ``auto`` start
  tracked over frames
  0..``--fit-frames``-1, the segment lengths fitted to every ``--fit-every``-th of those
  frames' silhouettes (:func:`humantrack.tracking.length_fit.fit_lengths`, driven by the
  silhouettes only, ``--fit-groups``, at 1/``--fit-scale``), then the whole clip tracked again
  from frame 0 with the fitted body, from frame 0's pose re-annealed with it (with
  ``--fit-restart``: or from the automatic start run again with the fitted body, whichever of
  the two costs less on frame 0);
* ``auto_refit`` (with ``--fit-track``): the lengths fitted as for ``auto_fit`` (over frames
  0..``--fit-frames``-1, the first track in process), then ``humantrack track`` with
  ``run.start = "auto"`` on the sequence with the fitted body as its
  ``groundtruth/shape.toml`` (linked under ``--out``/sequences/): the automatic start again
  with that body, and track's own tracking;
* ``auto_chosen`` (with ``--fit-lengths``, when ``auto`` runs too): of the ``auto`` and
  ``auto_fit`` tracks, the one whose estimates cost less on average (the fused cost, every
frame).

Each run fits the radii on frame 0. Prints one row per rig and start: the start's own error
(HumanEva mean marker distance at frame 0, mm), how far its pelvis and yaw are from the
truth, the hull's height, the facing evidence, the mean error over the frames and its ratio to
the truth start's. Writes ``errors.csv`` (every frame) and ``summary.csv`` into ``--out``.

    python pipelines/benchmark_start_rigs.py --out out/start_rigs
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack._jit import tune_openmp
from humantrack.body.kinematics import rest_height
from humantrack.body.shape import BodyShape
from humantrack.camera import humaneva_like_rig
from humantrack.camera.calibration_io import write_calibration_toml
from humantrack.camera.rig import BENCHMARK_RIGS, benchmark_rig
from humantrack.config import METHODS, TrackConfig
from humantrack.fileio import atomic_write_text
from humantrack.io.sequence import Sequence, write_shape_toml
from humantrack.jobs.studio import synthesize_default
from humantrack.tracking.auto_start import auto_start, hull_heading
from humantrack.tracking.body_model import BodyTrackingModel
from humantrack.tracking.length_fit import fit_lengths

try:  # run as a script: pipelines/ is on the path
    import start_common as common
except ImportError:  # imported as pipelines.benchmark_start_rigs
    from pipelines import start_common as common

#: Frames whose hull centres give the walking direction.
HEADING_FRAMES = (0, 3, 6, 9, 12)


def run_rig(rig: str, args: argparse.Namespace) -> tuple[list[dict], list[dict]]:
    """Film, start and track one rig; returns per-frame error rows and one row per start."""
    cameras = humaneva_like_rig() if rig == "ring" else benchmark_rig(rig)
    folder = synthesize_default(
        args.studio / rig, clips=[args.clip], cameras=cameras, max_frames=args.frames,
        record=False,
    )[0]  # fmt: skip
    seq = Sequence(folder)
    shape = seq.ground_truth_shape()
    truth_state = seq.ground_truth_states()[1][0]
    joints = seq.ground_truth_joints()[1]
    height = args.height or round(rest_height(shape) / 10.0) * 10.0
    lab = common.without_body(folder, args.out / "sequences" / rig)  # no groundtruth/shape.toml
    runs_dir = args.out / "runs" / f"seed{args.seed}"
    frames, starts = [], []
    runs: dict[str, tuple[np.ndarray, dict]] = {}

    def settings(*extra: str) -> TrackConfig:
        return common.track_settings(
            args.layers, args.particles, args.seed, args.frames, args.method,
            [f"tracker.scale={args.scale}", *args.set, *extra],
        )  # fmt: skip

    def add(mode: str, errors: np.ndarray, extra: dict) -> None:
        runs[mode] = (errors, extra)
        frames.extend(
            {"rig": rig, "start": mode, "frame": t, "error_mm": float(e)}
            for t, e in enumerate(errors)
        )
        starts.append(
            {"rig": rig, "start": mode, "mean_mm": float(errors.mean()),
             "frame0_mm": float(errors[0]), **extra}
        )  # fmt: skip
        print(f"{rig} {mode}: mean {errors.mean():.1f} mm, {extra}", flush=True)

    def start_numbers(state: np.ndarray, body: BodyShape) -> dict:
        return {
            "start_error_mm": float(common.errors_of(state, body, joints)[0]),
            "pelvis_mm": float(np.linalg.norm(state[:3] - truth_state[:3])),
            "yaw_deg": common.yaw_error_deg(state[3], truth_state[3]),
        }

    if not args.no_truth:
        t0 = time.perf_counter()
        truth = common.track_run(folder, runs_dir / f"{rig}-truth", settings("run.start=truth"))
        add("truth", truth.errors, {"start_error_mm": 0.0, "lost": truth.lost,
            "restarted": truth.restarted, "seconds": time.perf_counter() - t0})  # fmt: skip
    jobs = {  # mode -> (sequence folder, the start's settings)
        "auto": (lab, ["run.start=auto", f"subject.height_mm={height}"]),
        "auto_hull": (lab, ["run.start=auto"]),
        "auto_shape": (folder, ["run.start=auto"]),
    }
    modes = ["auto"] * (not args.no_auto) + ["auto_hull"] * args.hull + ["auto_shape"] * args.shape
    for mode in modes:
        t0 = time.perf_counter()
        where, extra = jobs[mode]
        run = common.track_run(where, runs_dir / f"{rig}-{mode}", settings(*extra))
        body = shape if run.start_shape is None else run.start_shape
        add(
            mode,
            run.errors,
            {
                **start_numbers(run.start_state, body),
                "hull_mm": run.start["hull_height_mm"],
                "stature_mm": run.start["stature_mm"],
                "facing": run.start["facing_evidence"],
                "warnings": len(run.start["warnings"]),
                "lost": run.lost,
                "restarted": run.restarted,
                "seconds": time.perf_counter() - t0,
                "cost_mean": float(np.mean(run.costs)),
            },
        )
        print(f"  {run.start['facing']}", flush=True)
    if args.fit_lengths:
        add("auto_fit", *auto_fit(seq, height, settings(), args, start_numbers, joints))
    if args.fit_track:  # the lengths fitted, then track's own automatic start with that body
        t0 = time.perf_counter()
        sils = common.full_silhouettes(seq, args.fit_frames, settings().silhouette)
        found = first_start(seq, sils, height, args)[0]
        body, _, fitted = fit_on_track(seq, sils, found, height, settings(), args)
        del fitted["scored_body"]
        fitted_dir = common.without_body(
            folder, args.out / "sequences" / f"{rig}-fitted-seed{args.seed}"
        )
        write_shape_toml(fitted_dir / "groundtruth" / "shape.toml", body)
        run = common.track_run(
            fitted_dir, runs_dir / f"{rig}-auto_refit", settings("run.start=auto")
        )
        add(
            "auto_refit",
            run.errors,
            {
                **start_numbers(run.start_state, body),
                "hull_mm": run.start["hull_height_mm"],
                "facing": run.start["facing_evidence"],
                "lost": run.lost,
                "restarted": run.restarted,
                "seconds": time.perf_counter() - t0,
                "cost_mean": float(np.mean(run.costs)),
                **fitted,
            },
        )
    if "auto" in runs and "auto_fit" in runs:  # the track that explains the frames better
        chosen = min(("auto", "auto_fit"), key=lambda m: runs[m][1]["cost_mean"])
        add("auto_chosen", runs[chosen][0], {**runs[chosen][1], "chosen": chosen})
    return frames, starts


def auto_fit(seq, height, config, args, start_numbers, joints) -> tuple[np.ndarray, dict]:
    """The ``auto_fit`` start, in process (the track job does not run it): the automatic start
    from the height, the track and the fit of the lengths (:func:`fit_on_track`), the second
    start, and the track with the fitted body; returns the errors and the summary's numbers."""
    t0 = time.perf_counter()
    sils = common.full_silhouettes(seq, args.frames, config.silhouette)
    found, walking = first_start(seq, sils, height, args)
    body, start, fitted = fit_on_track(seq, sils, found, height, config, args)
    if args.fit_restart:  # the automatic start again, with the fitted body
        again = auto_start(
            body, seq.cameras, sils[0], scale=args.scale,
            rng=np.random.default_rng([args.seed, 1]), walking=walking,
        ).state  # fmt: skip
        model = BodyTrackingModel(fitted["scored_body"], seq.cameras, scale=args.scale)
        model.set_frame(sils[0])
        frame0 = -model.log_likelihood(np.stack([start, again]))
        fitted["restart_kept"] = bool(frame0[1] < frame0[0])
        start = again if frame0[1] < frame0[0] else start
    del fitted["scored_body"]
    seconds = time.perf_counter() - t0
    costs: list[float] = []
    errors = common.errors_of(
        common.track_from(seq, sils, body, start, config, costs)[0], body, joints
    )
    extra = {
        **start_numbers(start, body),
        "hull_mm": found.hull.height,
        "stature_mm": found.stature,
        "facing": found.facing.evidence,
        "walked_mm": walking.distance_mm,
        "warnings": len(found.warnings),
        "seconds": seconds,
        "cost_mean": float(np.mean(costs)),
        **fitted,
    }
    return errors, extra


def first_start(seq, sils, height, args) -> tuple:
    """The automatic start from the height on frame 0 of ``sils``, in process, facing the hull's
    walking direction over :data:`HEADING_FRAMES`; returns it and that direction."""
    used = [f for f in HEADING_FRAMES if f < len(sils)]
    walking = hull_heading(seq.cameras, used, [sils[f] for f in used])
    found = auto_start(
        None, seq.cameras, sils[0], scale=args.scale, rng=np.random.default_rng([args.seed, 1]),
        height_mm=height, walking=walking,
    )  # fmt: skip
    return found, walking


def fit_on_track(seq, sils, found, height, config, args) -> tuple:
    """Track the automatic start over the first frames, fit the lengths to them (``--fit-rounds``
    times, each round tracking again with the last fitted body); returns the fitted body (radii
    of the stature: the tracker fits them again), frame 0's re-annealed pose and the fit's
    numbers for the summary."""
    body, start = found.shape, found.state
    stop = min(args.fit_frames, len(sils))
    used = list(range(0, stop, args.fit_every))
    for r in range(args.fit_rounds):
        tracked, tracked_body = common.track_from(seq, sils[:stop], body, start, config)
        fit = fit_lengths(
            tracked[used], height, seq.cameras, [sils[f] for f in used],
            rng=np.random.default_rng([args.seed, 2, r]), radii=tracked_body.radii,
            scale=args.fit_scale, sweeps=args.fit_sweeps, groups=args.fit_groups,
        )  # fmt: skip
        body, start = fit.shape.replace(radii=found.shape.radii), fit.states[0]
        factors = {f"f_{k}": round(v, 4) for k, v in fit.factors.items() if abs(v - 1.0) > 1e-9}
        print(
            f"  round {r}: lengths fitted on frames {used}: cost {fit.cost_before:.4f} -> "
            f"{fit.cost_after:.4f}, {fit.candidates} bodies, factors {factors}",
            flush=True,
        )
    extra = {"fit_cost_before": fit.cost_before, "fit_cost_after": fit.cost_after, **factors}
    extra["scored_body"] = fit.shape
    return body, start, extra


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/start_rigs"))
    parser.add_argument("--studio", type=Path, default=Path("out/start_rigs/studio"))
    parser.add_argument("--calibrations", type=Path, default=None)
    parser.add_argument(
        "--rigs", nargs="+", default=list(BENCHMARK_RIGS), choices=[*BENCHMARK_RIGS, "ring"]
    )
    parser.add_argument("--clip", default="walk")
    parser.add_argument("--frames", type=int, default=31, help="frames 0..N-1 (default 31)")
    parser.add_argument("--layers", type=int, default=5)
    parser.add_argument("--particles", type=int, default=200)
    parser.add_argument("--scale", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--method",
        default=None,
        choices=[m.name for m in METHODS],
        help="track's --method (default: track's own default, method 4)",
    )
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="a track setting"
    )
    parser.add_argument("--height", type=float, default=0.0, help="subject height, mm")
    parser.add_argument("--hull", action="store_true", help="also start without the height")
    parser.add_argument("--shape", action="store_true", help="also start with the true body")
    parser.add_argument("--no-auto", action="store_true", help="no start from the height")
    parser.add_argument(
        "--no-truth", action="store_true", help="no start from the truth (no ratios printed)"
    )
    parser.add_argument(
        "--fit-lengths", action="store_true", help="also the start with lengths fitted on a track"
    )
    parser.add_argument(
        "--fit-track",
        action="store_true",
        help="also the lengths fitted on a track, then track's automatic start with that body",
    )
    parser.add_argument("--fit-frames", type=int, default=15, help="frames tracked for the fit")
    parser.add_argument("--fit-every", type=int, default=3, help="every n-th of them is fitted")
    parser.add_argument("--fit-sweeps", type=int, default=2)
    parser.add_argument(
        "--fit-restart", action="store_true", help="after the fit, the automatic start again"
    )
    parser.add_argument("--fit-rounds", type=int, default=1, help="track-and-fit rounds")
    parser.add_argument("--fit-scale", type=int, default=4, help="resolution divisor of the fit")
    parser.add_argument("--fit-groups", nargs="+", default=None, help="LENGTH_GROUPS to fit")
    args = parser.parse_args(argv)
    if args.calibrations is not None:
        args.calibrations.mkdir(parents=True, exist_ok=True)
        for rig in BENCHMARK_RIGS:
            write_calibration_toml(args.calibrations / f"{rig}.toml", benchmark_rig(rig))
            print(f"wrote {args.calibrations / f'{rig}.toml'}")
    frames, starts = [], []
    for rig in args.rigs:
        f, s = run_rig(rig, args)
        frames += f
        starts += s
        args.out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out / "errors.csv", pd.DataFrame(frames).to_csv(index=False))
        atomic_write_text(
            args.out / "summary.csv", pd.DataFrame(starts).to_csv(index=False, float_format="%.4f")
        )
    table = pd.DataFrame(starts)
    print(
        "\n| rig | start | start error (mm) | frame 0 (mm) | pelvis (mm) | yaw (deg) | hull (mm) | "
        f"facing | mean 0-{args.frames - 1} (mm) | x truth | lost | restarts |\n"
        + "|---" * 12
        + "|"
    )
    counts = ("lost", "restarted")
    for rig, rows in table.groupby("rig", sort=False):
        truth = rows[rows.start == "truth"].mean_mm
        truth_mean = float(truth.iloc[0]) if len(truth) else float("nan")
        for _, r in rows.iterrows():
            auto = r.start != "truth"
            print(
                f"| {rig} | {r.start} | {r.start_error_mm:.1f} | {r.frame0_mm:.1f} | "
                + (f"{r.pelvis_mm:.0f} | {r.yaw_deg:.0f} | {r.hull_mm:.0f} | {r.facing} | "
                   if auto else "| | | | ")
                + f"{r.mean_mm:.1f} | {r.mean_mm / truth_mean:.2f} | "
                + " | ".join("" if pd.isna(r.get(k)) else f"{r.get(k):.0f}" for k in counts)
                + " |"
            )  # fmt: skip
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
