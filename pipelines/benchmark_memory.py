"""Peak memory of `humantrack track` against sequence length (issue: flat in length).

python pipelines/benchmark_memory.py                     # 100 and 400 frames, recording on
python pipelines/benchmark_memory.py --lengths 50,200 --no-record

The studio's walk (172 frames) is played forwards and backwards into a longer sequence folder
(videos, backgrounds, ground truth), so the tracker sees a continuous motion of any length.
Each length runs `humantrack track` in a fresh process; the peak resident set size of that
process (``ru_maxrss`` of the child) is printed beside the frames per second. Tiny filter
settings keep the run short: memory, not accuracy, is measured.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from humantrack._jit import tune_openmp
from humantrack.io.sequence import Sequence
from humantrack.jobs.studio import synthesize_default


def _ping_pong(n_source: int, length: int) -> np.ndarray:
    """Frame indices 0, 1, ..., n-1, n-2, ..., 1, 0, 1, ... of the given length."""
    period = np.concatenate([np.arange(n_source), np.arange(n_source - 2, 0, -1)])
    return np.resize(period, length)


def looped_sequence(source: Path, dest: Path, length: int) -> Path:
    """Write ``source`` played back and forth as a ``length``-frame sequence folder."""
    if (dest / "sequence.toml").exists():
        return dest
    tmp = dest.with_name(dest.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "video").mkdir(parents=True)
    seq = Sequence(source)
    order = _ping_pong(seq.n_frames, length)
    for name in ("calibration.toml", "studio.toml"):
        if (source / name).exists():
            shutil.copy2(source / name, tmp / name)
    shutil.copytree(source / "background", tmp / "background")
    (tmp / "groundtruth").mkdir()
    shutil.copy2(source / "groundtruth" / "shape.toml", tmp / "groundtruth" / "shape.toml")
    for table in ("states.csv", "joints.csv"):
        df = pd.read_csv(source / "groundtruth" / table).iloc[order].reset_index(drop=True)
        df["frame"] = np.arange(length)
        df.to_csv(tmp / "groundtruth" / table, index=False, float_format="%.6f")
    for cam in seq.camera_names:
        cap = cv2.VideoCapture(str(source / "video" / f"{cam}.avi"))
        frames = []
        while True:
            ok, image = cap.read()
            if not ok:
                break
            frames.append(image)
        cap.release()
        h, w = frames[0].shape[:2]
        out = cv2.VideoWriter(
            str(tmp / "video" / f"{cam}.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 60.0, (w, h)
        )
        for i in order:
            out.write(frames[i])
        out.release()
    text = (source / "sequence.toml").read_text()
    text = text.replace(f"n_frames = {seq.n_frames}", f"n_frames = {length}")
    text = text.replace('name = "s2like-walk"', f'name = "s2like-walk-looped{length}"')
    (tmp / "sequence.toml").write_text(text)
    tmp.rename(dest)
    return dest


def measure(
    sequence: Path, frames: int, out: Path, record: bool, settings: list[str] | None = None
) -> tuple[float, float]:
    """Run `humantrack track` on the first ``frames`` frames in a child process.

    Returns the child's peak resident memory (MiB) and its wall time (s).
    """
    cmd = [sys.executable, "-m", "humantrack", "track", str(sequence), "--out", str(out),
           "--frames", str(frames), "--force", "--set", "tracker.apf.layers=2",
           "--set", "tracker.apf.particles=50"]  # fmt: skip
    if not record:
        cmd.append("--no-record")
    for setting in settings or []:
        cmd += ["--set", setting]
    probe = (
        "import resource, subprocess, sys, time\n"
        "t = time.perf_counter(); r = subprocess.run(sys.argv[1:]).returncode\n"
        "dt = time.perf_counter() - t\n"
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, dt, r)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe, *cmd], capture_output=True, text=True, check=True
    )
    kib, seconds, code = result.stdout.split()[-3:]
    if code != "0":
        raise RuntimeError(f"track failed ({code}): {result.stderr[-2000:]}")
    return int(kib) / 1024.0, float(seconds)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lengths", default="100,400", help="comma-separated frame counts")
    parser.add_argument("--out", type=Path, default=Path("out/benchmark/memory"))
    parser.add_argument("--no-record", action="store_true", help="track without the .rrd")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="more track settings"
    )
    args = parser.parse_args()
    lengths = [int(v) for v in args.lengths.split(",")]
    walk = synthesize_default(None, clips=("walk",), record=False)[0]
    looped = looped_sequence(walk, args.out / f"walk{max(lengths)}", max(lengths))
    rows = []
    for n in lengths:
        t0 = time.perf_counter()
        mib, seconds = measure(looped, n, args.out / f"run{n}", not args.no_record, args.set)
        rows.append({"frames": n, "peak_rss_mib": round(mib, 1), "seconds": round(seconds, 1),
                     "frames_per_s": round(n / seconds, 2)})  # fmt: skip
        print(f"{n:5d} frames: peak RSS {mib:7.1f} MiB, {seconds:6.1f} s "
              f"({time.perf_counter() - t0:.0f} s with start-up)", flush=True)  # fmt: skip
    table = pd.DataFrame(rows)
    table["rss_vs_first"] = (table.peak_rss_mib / table.peak_rss_mib.iloc[0]).round(3)
    print(table.to_string(index=False))
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "memory.csv", index=False)
    print(f"written {args.out / 'memory.csv'}")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
