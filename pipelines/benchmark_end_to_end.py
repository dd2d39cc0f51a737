"""The whole ``humantrack track`` job, timed: serial and overlapped, with and without recording.

    python pipelines/benchmark_end_to_end.py [--clip walk] [--frames N] [--repeats 1]
        [--out out/benchmark-end-to-end] [--pose2sim /path/to/pose2sim-demo [--trial T]]
        [--pose2sim-frames N] [--pose2sim-record both|off|on] [--no-studio]
        [--set KEY=VALUE ...]

On the studio clip (default walk: 4 views of 656 x 490, improved silhouettes, the default
5 layers x 200 particles, from the first true state) the script

1. runs the job (:func:`humantrack.jobs.track.run_track`) four ways: without and with the
   recording, each with ``run.overlap`` false (every step of a frame in one thread, one frame
   after the other) and true (decoding and silhouettes of the next frames in a worker thread,
   the recording written in another: :mod:`humantrack.pipeline.prefetch`), and prints each
   run's frames per second and each step's seconds and share of the job;
2. times the parts alone on the same frames, decoded once into memory: decoding, OpenCV's
   MOG2 background subtractor (Zivkovic, "Improved adaptive Gaussian mixture model for
   background subtraction", ICPR 2004; its defaults) on every view, the improved silhouette
   chain (:class:`humantrack.pipeline.stages.SilhouetteStage`, backgrounds as the job makes
   them) and the tracker on those silhouettes (:class:`humantrack.tracking.tracker.BodyTracker`,
   no person region);
3. prints the ratios: the job's frames per second against MOG2's and the tracker's alone, and
   the overlapped job against the serial one.

With ``--pose2sim SESSION`` it also converts a trial of the Pose2Sim demonstration session and
times the job on it at its working size (``run.working_size``), from the automatic start,
without and with the recording, serial and overlapped (the parts alone need a known start, so
they are timed on the studio clip only). Its runs have no warm-up (the studio's, when it runs
first, compiles the kernels), and ``--pose2sim-frames`` and ``--pose2sim-record`` shorten
them: a lost track's restarts from the automatic start make the trial slow.

Every figure is measured by this run: each way's middle run of ``--repeats`` (the ways
interleaved, so that all see the same load; every run is printed), and the frames per second
of the parts alone from one pass. The process's CPU time (all threads) is printed beside the
wall time, and the machine line gives the load: on a shared machine a run with more threads
gets a larger share of the cores, which flatters the overlap.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np
from benchmark_common import machine_line

from humantrack._jit import tune_openmp
from humantrack.config import TrackConfig, load_config, parse_override
from humantrack.jobs.motion_prior import sequence_motion_prior
from humantrack.jobs.studio import synthesize_default
from humantrack.jobs.track import open_track_inputs, run_track
from humantrack.pipeline.runner import FramePacket
from humantrack.pipeline.stages import SilhouetteStage, block_downsample, sequence_backgrounds
from humantrack.silhouette.calibrate import calibrate_sequence
from humantrack.tracking.tracker import BodyTracker

#: The job's steps in the order printed (others follow).
STEPS = (
    "backgrounds",
    "start",
    "source",
    "wait:source",
    "SilhouetteStage",
    "PersonRegionStage",
    "TrackerStage",
    "PoseErrorStage",
    "ModelRenderStage",
    "sink:RerunSink",
    "wait:sink:RerunSink",
    "sink:RunFolderSink",
)


def job_runs(
    sequence: Path,
    out: Path,
    overrides: list[str],
    repeats: int,
    label: str,
    records: tuple[bool, ...] = (False, True),
    warmup: bool = True,
) -> list[dict]:
    """Time ``run_track`` on ``sequence`` without and with the recording, serial and
    overlapped; one row per way, steps in seconds: the middle run of ``repeats`` by wall time
    (of an even number, the slower of the two middle ones). ``records`` says which of
    without and with the recording to run; ``warmup`` runs 3 frames of each first, untimed."""
    ways = [(rec, ov) for rec in records for ov in (False, True)]
    runs: dict[tuple[bool, bool], list] = {w: [] for w in ways}
    for ov in (False, True) if warmup else ():  # kernels loaded, files in the page cache
        sets = [*overrides, "run.max_frames=3", f"run.overlap={str(ov).lower()}"]
        config = load_config(None, [parse_override(s) for s in sets])
        run_track(sequence, out / f"{label}-warmup", config, force=True, console=False)
    for _ in range(repeats):
        for rec, ov in ways:
            sets = [
                *overrides,
                f"output.record={str(rec).lower()}",
                f"run.overlap={str(ov).lower()}",
            ]
            config = load_config(None, [parse_override(s) for s in sets])
            folder = (
                out / f"{label}-{'record' if rec else 'norecord'}-{'overlap' if ov else 'serial'}"
            )
            cpu = time.process_time()
            result = run_track(sequence, folder, config, force=True, console=False)
            cpu = time.process_time() - cpu
            runs[(rec, ov)].append((result, cpu))
            print(
                f"  {label}: record {rec!s:<5} overlap {ov!s:<5} {result.seconds:7.1f} s "
                f"({(result.frames - result.start) / result.seconds:.2f} frames/s), "
                f"CPU {cpu:.1f} s",
                flush=True,
            )
    rows = []
    for rec, ov in ways:
        results = sorted(runs[(rec, ov)], key=lambda r: r[0].seconds)
        mid, cpu = results[len(results) // 2]
        frames = mid.frames - mid.start
        row = {
            "case": label,
            "record": rec,
            "overlap": ov,
            "frames": frames,
            "seconds": mid.seconds,
            "frames_per_s": frames / mid.seconds,
            "cpu_s": cpu,
        }
        steps = mid.stage_seconds
        for k in [*STEPS, *sorted(set(steps) - set(STEPS))]:
            row[k] = steps.get(k, 0.0)
        rows.append(row)
    return rows


def print_job(rows: list[dict]) -> None:
    """Each way's seconds per step, and its share of the job's wall time."""
    keys = [k for k in rows[0] if k not in ("case", "record", "overlap", "frames", "seconds")]
    keys = [k for k in keys if k == "frames_per_s" or any(r.get(k, 0.0) >= 0.05 for r in rows)]
    keys.remove("cpu_s")
    heads = [f"{'rec' if r['record'] else 'no rec'}/{'overlap' if r['overlap'] else 'serial'}"
             for r in rows]  # fmt: skip
    print(f"  {'step (s, % of the job)':<24}" + "".join(f"{h:>20}" for h in heads))
    print(f"  {'whole job':<24}" + "".join(f"{r['seconds']:>12.1f} (100%)" for r in rows))
    for k in keys:
        if k == "frames_per_s":
            print(f"  {'frames/s':<24}" + "".join(f"{r[k]:>20.2f}" for r in rows))
            cells = [f"{r['cpu_s']:.1f} ({100 * r['cpu_s'] / r['seconds']:.0f}%)" for r in rows]
            print(f"  {'CPU s (all threads)':<24}" + "".join(f"{c:>20}" for c in cells))
            continue
        cells = [f"{r.get(k, 0.0):.1f} ({100 * r.get(k, 0.0) / r['seconds']:.0f}%)" for r in rows]
        print(f"  {k:<24}" + "".join(f"{c:>20}" for c in cells))


def decoded_frames(sequence: Path, config: TrackConfig, frames: int):
    """The sequence opened as the job opens it, and its first ``frames`` frames decoded into
    memory (camera name to (H, W, 3) uint8, per frame), with the decoding's seconds."""
    inputs = open_track_inputs(sequence, config)
    seq = inputs.sequence
    n = min(frames, inputs.n_frames) if frames else inputs.n_frames
    t0 = time.perf_counter()
    images = [f.images for f in seq.frames(0, n)]
    return inputs, images, time.perf_counter() - t0


def parts_alone(sequence: Path, config: TrackConfig, frames: int) -> dict[str, float]:
    """Seconds of decoding, MOG2, the improved chain and the tracker alone on the same frames."""
    inputs, images, decode = decoded_frames(sequence, config, frames)
    seq, names = inputs.sequence, list(inputs.sequence.camera_names)
    out = {"frames": len(images), "decode": decode}

    subtractors = {c: cv2.createBackgroundSubtractorMOG2() for c in names}
    t0 = time.perf_counter()
    for views in images:
        for c in names:
            subtractors[c].apply(views[c])
    out["mog2"] = time.perf_counter() - t0

    backgrounds = sequence_backgrounds(seq, config.silhouette)
    backgrounds = calibrate_sequence(seq, backgrounds, config.silhouette)
    stage = SilhouetteStage(
        backgrounds, config.silhouette, names, None, ("improved",), calibrated=seq.cameras
    )
    masks = []
    t0 = time.perf_counter()
    for k, views in enumerate(images):
        packet = FramePacket(k, images=views)
        stage.process(packet)
        masks.append([packet.data["silhouettes"][c]["improved"] for c in names])
    out["silhouettes"] = time.perf_counter() - t0
    del images

    prior = sequence_motion_prior(seq) if config.tracker.search.prior == "mocap" else None
    rng = np.random.default_rng(config.run.seed)
    tracker = BodyTracker(inputs.shape, seq.cameras, config.tracker, rng, prior)
    tracker.initialise(inputs.initial_state)
    if config.tracker.fit_shape:
        tracker.fit_body(masks[0])
    scale = config.tracker.scale
    small = [[block_downsample(m, scale) for m in views] for views in masks]
    tracker.step(small[0])  # compiles what is not cached yet; not timed
    t0 = time.perf_counter()
    for views in small[1:]:
        tracker.step(views)
    out["tracker"] = (time.perf_counter() - t0) * len(small) / max(len(small) - 1, 1)
    return out


def print_ratios(rows: list[dict], alone: dict[str, float]) -> None:
    """Frames per second of the parts alone, and the job's against them."""
    n = alone["frames"]
    print(f"\n  parts alone on the same {n} frames (4 views each), frames/s:")
    for k in ("decode", "mog2", "silhouettes", "tracker"):
        print(f"    {k:<12} {n / alone[k]:8.2f}  ({1e3 * alone[k] / n:6.1f} ms/frame)")
    for r in rows:
        way = (
            f"{'record' if r['record'] else 'no record'}, {'overlap' if r['overlap'] else 'serial'}"
        )
        fps = r["frames_per_s"]
        print(
            f"  job ({way}): {fps:.2f} frames/s = {fps / (n / alone['mog2']):.3f} x MOG2's, "
            f"{fps / (n / alone['tracker']):.3f} x the tracker's alone"
        )
    for rec in sorted({r["record"] for r in rows}):
        s, o = (next(r for r in rows if r["record"] == rec and r["overlap"] == ov)
                for ov in (False, True))  # fmt: skip
        print(
            f"  overlapped / serial ({'record' if rec else 'no record'}): "
            f"{o['frames_per_s'] / s['frames_per_s']:.3f} x the frames/s"
        )


def pose2sim_sequence(session: Path, trial: str, out: Path) -> Path:
    """Convert a Pose2Sim trial into a sequence folder (as ``benchmark_pose2sim.py`` does)."""
    from humantrack.io.convert import convert

    t0 = time.perf_counter()
    seq = convert(session / trial, out / "sequence", force=True)
    print(
        f"  convert: {time.perf_counter() - t0:.1f} s ({seq.n_frames} frames x {len(seq.cameras)})"
    )
    return out / "sequence"


def end_to_end_rows(
    clip: str | None = "walk",
    frames: int = 0,
    repeats: int = 1,
    out: Path = Path("out/benchmark-end-to-end"),
    pose2sim: Path | None = None,
    trial: str = "balancing",
    sets: tuple[str, ...] = (),
    pose2sim_frames: int = 0,
    pose2sim_record: tuple[bool, ...] = (False, True),
) -> list[dict]:
    """Run the benchmark, printing its tables as it goes; returns one summary row per way of
    the job and per part alone (``case``, ``way``, ``frames``, ``seconds``, ``frames_per_s``):
    the section of ``pipelines/benchmark.py``. ``clip=None`` leaves the studio out."""
    base = [*sets] + ([f"run.max_frames={frames}"] if frames else [])
    summary = []
    if clip is not None:
        (folder,) = synthesize_default(clips=[clip], record=False)
        print(f"\n  studio {clip}: {folder}")
        rows = job_runs(folder, out, base, repeats, clip)
        print_job(rows)
        config = load_config(None, [parse_override(s) for s in base])
        alone = parts_alone(folder, config, frames)
        print_ratios(rows, alone)
        summary += [_summary(r) for r in rows]
        n = alone["frames"]
        for k in ("decode", "mog2", "silhouettes", "tracker"):
            summary.append(
                {"case": clip, "way": f"{k} alone", "frames": n, "seconds": alone[k],
                 "frames_per_s": n / alone[k]}
            )  # fmt: skip
    if pose2sim is not None:
        print(f"\n  Pose2Sim trial {trial}")
        seq = pose2sim_sequence(pose2sim, trial, out / "pose2sim")
        sets2 = [*sets, "run.start=auto"]
        sets2 += [f"run.max_frames={pose2sim_frames}"] if pose2sim_frames else []
        p2s = job_runs(seq, out / "pose2sim", sets2, repeats, trial, pose2sim_record, False)
        print_job(p2s)
        summary += [_summary(r) for r in p2s]
    return summary


def _summary(row: dict) -> dict:
    """A job row with the keys every summary row has (the CSV of ``pipelines/benchmark.py``)."""
    way = f"job, {'record' if row['record'] else 'no record'}, "
    way += "overlap" if row["overlap"] else "serial"
    keys = ("frames", "seconds", "frames_per_s")
    return {"case": row["case"], "way": way} | {k: row[k] for k in keys}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--clip", default="walk", help="studio clip (default walk)")
    p.add_argument("--no-studio", action="store_true", help="only the Pose2Sim trial")
    p.add_argument("--frames", type=int, default=0, help="only the first N frames (0: all)")
    p.add_argument("--repeats", type=int, default=1, help="timed runs of each way (median)")
    p.add_argument("--out", type=Path, default=Path("out/benchmark-end-to-end"))
    p.add_argument("--pose2sim", type=Path, default=None, help="Pose2Sim session folder")
    p.add_argument("--trial", default="balancing", help="trial of the Pose2Sim session")
    p.add_argument("--pose2sim-frames", type=int, default=0, help="its first N frames (0: all)")
    p.add_argument(
        "--pose2sim-record",
        choices=("both", "off", "on"),
        default="both",
        help="the trial's runs without the recording, with it, or both (default)",
    )
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args()
    print(machine_line(), flush=True)
    end_to_end_rows(
        None if args.no_studio else args.clip,
        args.frames,
        args.repeats,
        args.out,
        args.pose2sim,
        args.trial,
        tuple(args.set),
        args.pose2sim_frames,
        {"both": (False, True), "off": (False,), "on": (True,)}[args.pose2sim_record],
    )
    print(f"\n{machine_line()}")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
