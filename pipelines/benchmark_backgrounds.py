"""Time the plate-free background step of ``track`` on a sequence, per camera and per phase.

Runs what ``humantrack track`` runs before its first frame: ``sequence_backgrounds`` (the
masked median of the trial and of ``silhouette.background.other_trials``, and their vote) and
``calibrate_sequence``, with the settings of a run's ``config.toml``. Prints the wall time, the
seconds per camera (between the log lines), and with ``--profile`` the phases as cProfile
counts them (cumulative seconds of the functions that make each phase; cProfile's own
overhead is included, so the profiled total is a little longer than the unprofiled one).
``--save`` writes every camera's background (means, variances, unknown, the pixels another
trial supplied) to an ``.npz``; ``--compare`` reads another such file and prints how far the
two differ, per camera.

    python pipelines/benchmark_backgrounds.py /path/to/sequence --config run/config.toml \
        --save out/bg.npz --profile
    python pipelines/benchmark_backgrounds.py /path/to/sequence --config run/config.toml \
        --compare out/bg.npz
    python pipelines/benchmark_backgrounds.py /path/to/studio/balance --ignore-plates

Without ``--config`` the settings are the defaults of ``humantrack track``.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import os
import pstats
import time
from pathlib import Path

import numpy as np

from humantrack._jit import tune_openmp
from humantrack.config import load_config
from humantrack.io.sequence import Sequence
from humantrack.pipeline.stages import sequence_backgrounds
from humantrack.silhouette.calibrate import calibrate_sequence

#: Phase -> (file suffix, function name, caller's function name or None for every caller).
PHASES = {
    "decoding and reduction (the sampled frames)": ("plate_free.py", "gather_frames", None),
    "median and MAD (kernel, every pass)": ("plate_free.py", "masked_median", None),
    "exposure gains of the frames": ("exposure.py", "exposure_gains", "plate_free_background"),
    "exposure gains of the frames (one call)": ("exposure.py", "frame_gains", None),
    "frames brought to one exposure": ("exposure.py", "apply_gains", "plate_free_background"),
    "foregrounds (pixels touched, the rounds)": (
        "background.py",
        "foreground",
        "plate_free_background",
    ),
    "foregrounds (one call per pass)": (
        "background.py",
        "foreground_frames",
        "plate_free_background",
    ),
    "cleanup of those foregrounds": ("cleanup.py", "cleanup", "plate_free_background"),
    "relabelling (step 3)": ("plate_free.py", "_relabel", None),
    "vote of the trials": ("other_trials.py", "combine_trials", None),
    "sequence calibration (calibrate_sequence)": ("calibrate.py", "calibrate_sequence", None),
}


def _phase_seconds(stats: pstats.Stats) -> dict[str, float]:
    out = {}
    for phase, (suffix, name, caller) in PHASES.items():
        total = 0.0
        for (path, _, func), (_, _, _, cum, callers) in stats.stats.items():
            if func != name or not path.endswith(suffix):
                continue
            if caller is None:
                total += cum
            else:
                total += sum(v[3] for (_, _, f), v in callers.items() if f == caller)
        out[phase] = total
    return out


def _save(path: Path, backgrounds: dict) -> None:
    arrays = {}
    for cam, bg in backgrounds.items():
        arrays[f"{cam}/means"] = bg.model.means
        arrays[f"{cam}/variances"] = bg.model.variances
        arrays[f"{cam}/unknown"] = bg.unknown if bg.unknown is not None else np.zeros(0, bool)
        arrays[f"{cam}/calibration"] = np.array(repr(bg.calibration))
    np.savez_compressed(path, **arrays)


def _compare(path: Path, backgrounds: dict) -> None:
    ref = np.load(path)
    for cam, bg in backgrounds.items():
        a, b = bg.model.means[0].astype(np.float64), ref[f"{cam}/means"][0].astype(np.float64)
        diff = np.abs(a - b).max(axis=2)
        sa = np.sqrt(bg.model.variances[0].astype(np.float64))
        sb = np.sqrt(ref[f"{cam}/variances"][0].astype(np.float64))
        ua, ub = bg.unknown, ref[f"{cam}/unknown"]
        same = (
            np.array_equal(bg.model.means, ref[f"{cam}/means"])
            and np.array_equal(bg.model.variances, ref[f"{cam}/variances"])
            and np.array_equal(bg.unknown, ref[f"{cam}/unknown"])
        )
        print(f"camera {cam}: means, variances and unknown {'identical' if same else 'differ'}")
        print(
            f"camera {cam}: mean differs by > 0.5 level at {100 * (diff > 0.5).mean():.3f}% "
            f"of the pixels, > 8 levels at {100 * (diff > 8).mean():.3f}%, at most "
            f"{diff.max():.1f}; sigma differs by > 1 level at "
            f"{100 * (np.abs(sa - sb).max(axis=2) > 1).mean():.3f}%; unknown "
            f"{100 * ua.mean():.3f}% against {100 * ub.mean():.3f}%, in one only "
            f"{100 * (ua != ub).mean():.3f}%"
        )
        print(f"  calibration now:    {bg.calibration!r}")
        print(f"  calibration before: {ref[f'{cam}/calibration']}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sequence", type=Path)
    parser.add_argument("--config", type=Path, default=None, help="a run's config.toml")
    parser.add_argument("--working-size", type=int, default=None, help="default: the config's")
    parser.add_argument(
        "--frames", type=int, default=None, help="silhouette.background.plate_free_frames"
    )
    parser.add_argument(
        "--ignore-plates", action="store_true", help="estimate without the plates (studio)"
    )
    parser.add_argument("--profile", action="store_true", help="the phases, by cProfile")
    parser.add_argument("--save", type=Path, default=None, help="write the backgrounds (.npz)")
    parser.add_argument("--compare", type=Path, default=None, help="an .npz of --save")
    args = parser.parse_args()
    config = load_config(args.config)
    if args.frames is not None:
        bc = dataclasses.replace(config.silhouette.background, plate_free_frames=args.frames)
        sil = dataclasses.replace(config.silhouette, background=bc)
        config = dataclasses.replace(config, silhouette=sil)
    size = config.run.working_size if args.working_size is None else args.working_size
    seq = Sequence(args.sequence, working_size=size)
    print(f"load average at the start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    stamps = []

    def log(line: str) -> None:
        stamps.append(time.perf_counter())
        print(f"  {line}")

    profiler = cProfile.Profile() if args.profile else None
    t0 = time.perf_counter()
    if profiler is not None:
        profiler.enable()
    plates = not args.ignore_plates
    backgrounds = sequence_backgrounds(seq, config.silhouette, log=log, plates=plates)
    t1 = time.perf_counter()
    backgrounds = calibrate_sequence(seq, backgrounds, config.silhouette)
    t2 = time.perf_counter()
    if profiler is not None:
        profiler.disable()
    per_camera = np.diff([t0, *stamps])
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"backgrounds {t1 - t0:.2f} s, calibrate_sequence {t2 - t1:.2f} s, both {t2 - t0:.2f} s")
    print("per camera: " + ", ".join(f"{s:.2f} s" for s in per_camera))
    if profiler is not None:
        phases = _phase_seconds(pstats.Stats(profiler))
        for phase, seconds in phases.items():
            print(f"| {phase} | {seconds:.2f} | {100 * seconds / (t2 - t0):.1f}% |")
    if args.save is not None:
        _save(args.save, backgrounds)
        print(f"wrote {args.save}")
    if args.compare is not None:
        _compare(args.compare, backgrounds)
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
