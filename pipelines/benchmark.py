"""Benchmark suite: every speed figure of the project on this machine, as tables and CSV.

    python pipelines/benchmark.py [--quick] [--out out/benchmark] [--repeats 3]

Every figure is the median of ``--repeats`` timed runs after a warm-up (Numba compiled first).
Sections, each also written to ``<out>/<name>.csv`` (times in seconds):

1. ``likelihood``: counts of 200 posed particles in one view per second at full, 1/2 and 1/4
   resolution: the scan-line kernel (16 or 8 ring points, one thread or all), the drawn-mask
   path and a plain NumPy reference (Qhull hulls, half-plane tests; a few particles), with
   speed-ups.
2. ``kernel_split``: microseconds per view-evaluation of the kernel's steps (projection, cone
   spans, bit counting), one thread.
3. ``kinematics``: forward kinematics of 200 states (once per layer, for all views).
4. ``tracker``: frames per second of the tracker in the paper's configuration (5 layers x 200
   particles x 4 views, full-size masks in) at 1/4, 1/2 and full resolution, and the time per
   frame split into the likelihood (of which kinematics), preparing the silhouettes, resampling,
   diffusion, the annealing exponent and the rest.
5. ``scaling``: time per frame against particles (50 to 1000) and views (1 to 8).
6. ``length``: time per frame and memory along the 242-frame balance clip, in quarters.
7. ``accuracy``: the 3-D error beside the frames per second of every resolution, particle
   count and ring size (method 3 of the paper's experiment on the studio jog, several seeds).
8. ``silhouettes``: the improved chain's stages per view-frame (``benchmark_silhouettes.py``).
9. ``studio``: the studio renderer's stages per view-frame (``benchmark_studio.py``).
10. ``end_to_end``: the whole ``humantrack track`` job on the clip, without and with the
    recording, serial and overlapped, each step's share, and MOG2, the silhouette chain and
    the tracker alone on the same frames, with the ratios (``benchmark_end_to_end.py``; with
    ``--pose2sim SESSION`` also on the Pose2Sim demo trial at its working size).

The tracker sections use the studio clip's true person masks (``--clip``, default walk), so
that they time the tracker alone; the accuracy section uses extracted silhouettes.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
from collections.abc import Callable
from pathlib import Path

from benchmark_accuracy import accuracy_rows
from benchmark_common import Clip, machine_line, print_table, write_csv
from benchmark_likelihood import kernel_split_rows, kinematics_rows, likelihood_rows
from benchmark_tracking import MS_KEYS, length_rows, scaling_rows, tracker_rows

from humantrack._jit import tune_openmp


def _sibling(name: str):  # noqa: ANN202
    path = Path(__file__).with_name(f"{name}.py")
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _studio_rows(clip: str, repeats: int) -> list[dict]:
    runs = [_sibling("benchmark_studio").measure(clip, 10, 0) for _ in range(repeats)]
    rows = []
    for stage in ("render", "sensor", "encode"):
        ms = 1e3 * statistics.median(r[stage] for r in runs)
        rows.append({"stage": stage, "ms_per_view_frame": ms})
    total = sum(r["ms_per_view_frame"] for r in rows)
    rows.append({"stage": "total", "ms_per_view_frame": total, "view_frames_per_s": 1e3 / total})
    for r in rows:
        r.setdefault("view_frames_per_s", 1e3 / r["ms_per_view_frame"])
    return rows


def _silhouette_rows(clip: str, frames: int) -> list[dict]:
    med, samples = _sibling("benchmark_silhouettes").measure(clip, frames)
    return [
        {"stage": k, "ms_per_view_frame": 1e3 * v, "view_frames_per_s": 1 / v, "samples": samples}
        for k, v in med.items()
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer frames, repeats and settings")
    parser.add_argument("--out", type=Path, default=Path("out/benchmark"), help="CSV folder")
    parser.add_argument("--clip", default="walk", help="studio clip for speed (default: walk)")
    parser.add_argument("--frames", type=int, default=None, help="frames per tracker run")
    parser.add_argument("--repeats", type=int, default=None, help="timed repeats (median)")
    parser.add_argument(
        "--only", default=None, help="comma-separated sections (default: all), e.g. tracker"
    )
    parser.add_argument(
        "--pose2sim", type=Path, default=None, help="Pose2Sim session (end-to-end section)"
    )
    args = parser.parse_args()
    quick = args.quick
    frames = args.frames or (6 if quick else 21)
    repeats = args.repeats or (1 if quick else 3)
    print(f"{machine_line()}; clip {args.clip}, {frames - 1} timed frames, median of {repeats}")
    clip = Clip(args.clip, frames)
    sections: dict[str, tuple[str, Callable[[], list[dict]]]] = {
        "likelihood": (
            "1. likelihood counts of 200 posed particles in one view (camera C1)",
            lambda: likelihood_rows(clip, max(5, 3 * repeats)),
        ),
        "kernel_split": (
            "2. counting kernel, microseconds per view-evaluation by step (one thread)",
            lambda: kernel_split_rows(clip, max(5, 3 * repeats)),
        ),
        "kinematics": (
            "3. forward kinematics of 200 states",
            lambda: kinematics_rows(clip, max(5, 3 * repeats)),
        ),
        "tracker": (
            "4. tracker, 5 layers x 200 particles x 4 views, full-size masks in; time per frame",
            lambda: tracker_rows(clip, repeats),
        ),
        "scaling": (
            "5. time per frame at 1/2 against particles and views (8 ring points, all threads)",
            lambda: scaling_rows(
                clip,
                repeats,
                (50, 200, 1000) if quick else (50, 100, 200, 500, 1000),
                (1, 4, 8) if quick else (1, 2, 4, 8),
                scale=2,
            ),
        ),
        "length": (
            "6. time per frame and memory along the balance clip (1/2, defaults)",
            lambda: length_rows("balance", 2, 2 if quick else 4),
        ),
        "accuracy": (
            "7. 3-D error beside speed: method 3 on the studio jog from its first true state",
            lambda: accuracy_rows(
                "jog",
                30 if quick else None,
                (4, 2) if quick else (4, 2, 1),
                (200,) if quick else (100, 200, 500),
                (16, 8),
                (0, 1) if quick else (0, 1, 2),
            ),
        ),
        "silhouettes": (
            "8. improved silhouette chain per view-frame, 656 x 490 (benchmark_silhouettes.py)",
            lambda: _silhouette_rows(args.clip, 6 if quick else 31),
        ),
        "studio": (
            "9. studio renderer per view-frame, 656 x 490 (benchmark_studio.py, 10 frames)",
            lambda: _studio_rows(args.clip, repeats),
        ),
        "end_to_end": (
            "10. the whole track job, serial and overlapped (benchmark_end_to_end.py)",
            lambda: _sibling("benchmark_end_to_end").end_to_end_rows(
                args.clip, 30 if quick else 0, 1, args.out / "end_to_end", args.pose2sim
            ),
        ),
    }
    chosen = list(sections) if args.only is None else [s for s in args.only.split(",") if s]
    unknown = [s for s in chosen if s not in sections]
    if unknown:
        parser.error(f"--only: unknown section(s) {unknown}; expected some of {list(sections)}")
    for name in chosen:
        title, run = sections[name]
        rows = run()
        print_table(title, rows, MS_KEYS)
        write_csv(args.out / f"{name}.csv", rows)
    print(f"\n{machine_line()}\nCSV in {args.out.resolve()}")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
