"""Benchmark suite: silhouette likelihood and tracker speed on this machine, tables and CSV.

    python pipelines/benchmark.py [--quick] [--out out/benchmark] [--clip walk] [--repeats 3]

Sections (every figure the median of ``--repeats`` timed runs after a Numba warm-up):

1. ``likelihood.csv``: evaluations per second of the bi-directional silhouette likelihood of
   200 particles in one view at full, 1/2 and 1/4 resolution, for the scan-line counts
   (``view_costs(method="scanline")``, the default, serial and threaded), the drawn-mask path
   (``method="masks"``) and a plain NumPy reference (Qhull hulls, half-plane tests over the
   image; a few particles only), with speed-ups.
2. ``tracker.csv``: frames per second of :class:`~humantrack.tracking.tracker.BodyTracker` in
   the paper's configuration (5 layers x 200 particles x 4 views) on the studio clip's
   ground-truth person masks, at 1/4, 1/2 and full resolution, with either counting path, and
   the time split into forward kinematics, projection and counting (the rest of
   ``view_costs``), and the filter itself (resampling, diffusion, beta search, the estimate).
3. ``scaling.csv``: time per frame against particles (50 to 1000) and views (1 to 8: the rig's
   cameras reused) at 1/4 resolution, forward kinematics in one thread.

``kinematics.csv`` (1b) times forward kinematics of 200 states as the library runs it (threaded
from 64 states) and in one thread: on a 2-core machine shared with other jobs a threaded call
can wait ~12 ms for its second thread. Tracker rows with ``kinematics_threads = 1`` run it in
one thread.

Accuracy hook: every tracker run also records the mean 3-D error (mm) over its timed frames
(``mean_error_mm``, from the first frame's true state); a fuller accuracy-versus-cost study can
extend :func:`track_timed` and the CSV rows without changing the timing. ``--studio`` adds the
studio renderer's figures from ``pipelines/benchmark_studio.py``.
"""

from __future__ import annotations

import argparse
import csv
import functools
import importlib.util
import os
import platform
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numba
import numpy as np

import humantrack.body._kernels as body_kernels
import humantrack.body.kinematics as kinematics_module
import humantrack.likelihood.silhouette as silhouette_module
import humantrack.tracking.body_model as body_model_module
from humantrack.body.kinematics import forward_kinematics, markers
from humantrack.io.sequence import Sequence
from humantrack.jobs import synthesize_default
from humantrack.likelihood.counting import multiview_counts, prepare_silhouettes
from humantrack.likelihood.silhouette import overlap_counts, view_costs
from humantrack.metrics import pose_error_3d
from humantrack.render._reference import render_masks_reference
from humantrack.render.rasterize import block_downsample, rasterize_poses
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.body_model import default_sigma
from humantrack.tracking.tracker import BodyTracker, TrackerConfig

SCALES = (1, 2, 4)


def median_seconds(fn: Callable[[], object], repeats: int, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


class Clip:
    """The studio clip: cameras, body shape, true states and joints, true person masks."""

    def __init__(self, name: str, frames: int) -> None:
        (folder,) = synthesize_default(clips=[name], record=False)
        seq = Sequence(folder)
        shape = seq.ground_truth_shape()
        states = seq.ground_truth_states()
        joints = seq.ground_truth_joints()
        if shape is None or states is None or joints is None:
            raise SystemExit(f"{folder}: the benchmark needs the studio's ground truth")
        self.name = name
        self.cameras = seq.cameras
        self.shape = shape
        n = min(frames, len(states[0]))
        self.states = states[1][:n]
        self.joints = joints[1][:n]
        self.masks = [
            [seq.ground_truth_mask(c.name, int(f)) for c in self.cameras] for f in states[0][:n]
        ]

    def particles(self, n: int, seed: int = 0) -> np.ndarray:
        """``n`` states around the first true state, spread by one frame's diffusion."""
        rng = np.random.default_rng(seed)
        return self.states[0] + rng.normal(size=(n, self.states.shape[1])) * default_sigma()


# --- 1. likelihood ------------------------------------------------------------------------------


def likelihood_rows(clip: Clip, repeats: int, n: int = 200, n_numpy: int = 3) -> list[dict]:
    """Evaluations per second of one view's likelihood at every scale and by every path."""
    states = clip.particles(n)
    rows = []
    for scale in SCALES:
        small = block_downsample(clip.masks[0][0], scale)
        per_s = _likelihood_rates(clip, states, small, scale, repeats, n_numpy)
        h, w = small.shape
        for method, rate in per_s.items():
            rows.append(
                {
                    "scale": scale,
                    "image": f"{w}x{h}",
                    "method": method,
                    "evals_per_s": rate,
                    "us_per_eval": 1e6 / rate,
                    "speedup_vs_masks": rate / per_s["masks"],
                    "speedup_vs_numpy": rate / per_s["numpy reference"],
                }
            )
    return rows


def _likelihood_rates(
    clip: Clip, states: np.ndarray, small: np.ndarray, scale: int, repeats: int, n_numpy: int
) -> dict[str, float]:
    """Per second, for one view: the counts of every path from given part poses (forward
    kinematics, the same for every path, timed on its own)."""
    cam, n = clip.cameras[0], len(states)
    poses = forward_kinematics(states, clip.shape)
    views = prepare_silhouettes([cam], [small], scale)  # once per frame in the tracker

    def scanline() -> np.ndarray:
        return multiview_counts(poses, clip.shape, [cam], views)[:, 0]

    def masks() -> np.ndarray:
        return overlap_counts(rasterize_poses(poses, clip.shape, cam, scale), small)

    few = forward_kinematics(states[:n_numpy], clip.shape)

    def numpy_reference() -> np.ndarray:
        return overlap_counts(render_masks_reference(few, clip.shape, cam, scale), small)

    if not np.array_equal(scanline(), masks()):
        raise AssertionError(f"scan-line and mask counts differ at 1/{scale}")
    timings = {
        "scanline": median_seconds(scanline, repeats),
        "scanline threads": _threaded(scanline, repeats),
        "masks": median_seconds(masks, repeats),
    }
    t_np = median_seconds(numpy_reference, max(1, repeats // 3), warmup=0)
    return {k: n / v for k, v in timings.items()} | {"numpy reference": n_numpy / t_np}


def kinematics_rows(clip: Clip, repeats: int, n: int = 200) -> list[dict]:
    """Forward kinematics of ``n`` states per second, as the library runs it and in one thread
    (see :func:`_serial_kinematics`)."""
    states = clip.particles(n)
    rows = []
    for label, serial in (("auto", False), ("1", True)):
        with _serial_kinematics(serial):
            t = median_seconds(lambda: forward_kinematics(states, clip.shape), repeats)
        rows.append({"threads": label, "states_per_s": n / t, "ms_per_call": 1e3 * t})
    return rows


@contextmanager
def _serial_kinematics(enabled: bool) -> Iterator[None]:
    """Run forward kinematics single-threaded at every batch size.

    Uses a fresh, uncached compile of the kernel: with ``cache=True`` the library's serial and
    threaded compiles of the same function share one cache entry (Numba's index key has no
    compile flags), so its "serial" kernel can be the threaded one.
    """
    if not enabled:
        yield
        return
    global _FK_SERIAL
    if _FK_SERIAL is None:
        _FK_SERIAL = numba.njit(body_kernels._forward_kinematics.py_func)
    with (
        _replaced(kinematics_module, "_PARALLEL_MIN", 1 << 62),
        _replaced(body_kernels, "_forward_kinematics_serial", _FK_SERIAL),
    ):
        yield


_FK_SERIAL = None


def _threaded(fn: Callable[[], object], repeats: int) -> float:
    """:func:`median_seconds` with the scan-line kernel forced onto all threads."""
    with _replaced(silhouette_module, "PARALLEL_MIN", 1):
        return median_seconds(fn, repeats)


# --- 2. tracker ---------------------------------------------------------------------------------


@contextmanager
def _replaced(module: object, name: str, value: object) -> Iterator[None]:
    """Set ``module.name`` to ``value`` for the duration (where the library looks it up)."""
    original = getattr(module, name)
    setattr(module, name, value)
    try:
        yield
    finally:
        setattr(module, name, original)


def _timer(fn: Callable, bucket: list[float]) -> Callable:
    """``fn`` that adds its wall time to ``bucket[0]``."""

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            bucket[0] += time.perf_counter() - t0

    return timed


def track_timed(
    clip: Clip,
    scale: int,
    particles: int = 200,
    layers: int = 5,
    views: int = 4,
    method: str = "scanline",
    seed: int = 0,
    serial_kinematics: bool = False,
) -> dict:
    """Track the clip's frames once; seconds per frame in total and per part of the work.

    The first frame is tracked untimed (warm-up). ``views`` > 4 reuses the rig's cameras and
    their masks. ``method`` is passed to :func:`view_costs` through the tracking model;
    ``serial_kinematics`` runs forward kinematics single-threaded whatever the batch size.
    """
    k = np.arange(views) % len(clip.cameras)
    cameras = [clip.cameras[i] for i in k]
    frames = [[block_downsample(f[i], scale) for i in k] for f in clip.masks]
    config = TrackerConfig(apf=APFConfig(layers=layers, particles=particles), scale=scale)
    tracker = BodyTracker(clip.shape, cameras, config, np.random.default_rng(seed))
    tracker.initialise(clip.states[0])
    likelihood, kinematics = [0.0], [0.0]
    scored = _timer(functools.partial(view_costs, method=method), likelihood)
    with (
        _replaced(body_model_module, "view_costs", scored),
        _replaced(silhouette_module, "forward_kinematics", _timer(forward_kinematics, kinematics)),
        _serial_kinematics(serial_kinematics),
    ):
        tracker.step(frames[0])  # warm-up, untimed
        likelihood[0] = kinematics[0] = 0.0
        t0 = time.perf_counter()
        estimates = [tracker.step(silhouettes).state for silhouettes in frames[1:]]
        total = time.perf_counter() - t0
    n = len(frames) - 1
    error = pose_error_3d(markers(np.array(estimates), clip.shape), clip.joints[1 : n + 1])
    return {
        "s_per_frame": total / n,
        "kinematics": kinematics[0] / n,
        "projection_counting": (likelihood[0] - kinematics[0]) / n,
        "filter_rest": (total - likelihood[0]) / n,
        "mean_error_mm": float(error.mean()),
    }


def _median_runs(repeats: int, **kwargs) -> dict:
    runs = [track_timed(**kwargs) for _ in range(repeats)]
    return {key: statistics.median(r[key] for r in runs) for key in runs[0]}


def tracker_rows(clip: Clip, repeats: int, quick: bool) -> list[dict]:
    """Frames per second in the paper's configuration at every scale and by every path."""
    variants = [("scanline", False), ("scanline", True)]
    if not quick:
        variants.append(("masks", False))
    rows = []
    for scale in (4, 2, 1):
        for method, serial in variants:
            r = _median_runs(
                repeats, clip=clip, scale=scale, method=method, serial_kinematics=serial
            )
            rows.append(
                {
                    "scale": scale,
                    "method": method,
                    "kinematics_threads": "1" if serial else "auto",
                    "fps": 1.0 / r["s_per_frame"],
                }
                | r
            )
    return rows


def scaling_rows(clip: Clip, repeats: int, particles: tuple[int, ...], views: tuple[int, ...]):
    """Time per frame against particles (4 views) and views (200 particles), at 1/4, with
    forward kinematics in one thread (so that its thread start-up does not hide the trend)."""
    rows = []
    for n in particles:
        r = _median_runs(repeats, clip=clip, scale=4, particles=n, serial_kinematics=True)
        rows.append({"vary": "particles", "particles": n, "views": 4} | r)
    for k in views:
        r = _median_runs(repeats, clip=clip, scale=4, views=k, serial_kinematics=True)
        rows.append({"vary": "views", "particles": 200, "views": k} | r)
    return rows


# --- output -------------------------------------------------------------------------------------


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


def print_table(title: str, rows: list[dict], ms_keys: tuple[str, ...] = ()) -> None:
    """Print rows as an aligned table; keys in ``ms_keys`` shown in milliseconds."""
    print(f"\n{title}", flush=True)
    keys = list(rows[0])
    cells = [[k + (" (ms)" if k in ms_keys else "") for k in keys]]
    for r in rows:
        cells.append([_fmt(1e3 * r[k] if k in ms_keys else r[k]) for k in keys])
    widths = [max(len(c[i]) for c in cells) for i in range(len(keys))]
    for c in cells:
        print("  " + "  ".join(s.rjust(wd) for s, wd in zip(c, widths, strict=True)), flush=True)


def write_csv(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({k: _fmt(v) for k, v in r.items()} for r in rows)


def _studio_rows(clip: str, repeats: int) -> list[dict]:
    path = Path(__file__).with_name("benchmark_studio.py")
    spec = importlib.util.spec_from_file_location("benchmark_studio", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    runs = [module.measure(clip, 10, 0) for _ in range(repeats)]
    stages = ("render", "sensor", "encode")
    return [
        {"stage": k, "ms_per_view_frame": 1e3 * statistics.median(r[k] for r in runs)}
        for k in stages
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer frames, repeats and points")
    parser.add_argument("--out", type=Path, default=Path("out/benchmark"), help="CSV folder")
    parser.add_argument("--clip", default="walk", help="studio clip (default: walk)")
    parser.add_argument("--frames", type=int, default=None, help="frames per tracker run")
    parser.add_argument("--repeats", type=int, default=None, help="timed repeats (median)")
    parser.add_argument("--studio", action="store_true", help="add the studio renderer")
    args = parser.parse_args()
    frames = args.frames or (4 if args.quick else 11)
    repeats = args.repeats or (1 if args.quick else 3)

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"numba threads {numba.get_num_threads()} ({numba.threading_layer()}); load average "
        f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}; clip {args.clip}, "
        f"{frames - 1} timed frames per tracker run, median of {repeats}"
    )
    clip = Clip(args.clip, frames)
    quick = args.quick
    sections: dict[str, tuple[str, Callable[[], list[dict]]]] = {
        "likelihood": (
            "1. likelihood counts of 200 posed particles in one view (camera C1)",
            lambda: likelihood_rows(clip, max(5, 3 * repeats)),
        ),
        "kinematics": (
            "1b. forward kinematics of 200 particles (once per layer for all views)",
            lambda: kinematics_rows(clip, max(5, 3 * repeats)),
        ),
        "tracker": (
            "2. tracker, 5 layers x 200 particles x 4 views; time per frame",
            lambda: tracker_rows(clip, repeats, quick),
        ),
        "scaling": (
            "3. time per frame at 1/4 against particles and views (kinematics 1 thread)",
            lambda: scaling_rows(
                clip,
                repeats,
                (50, 200, 1000) if quick else (50, 100, 200, 500, 1000),
                (1, 4, 8) if quick else (1, 2, 4, 8),
            ),
        ),
    }
    if args.studio:
        sections["studio"] = (
            "studio renderer per view-frame (pipelines/benchmark_studio.py, 10 frames)",
            lambda: _studio_rows(args.clip, repeats),
        )
    ms = ("s_per_frame", "kinematics", "projection_counting", "filter_rest")
    for name, (title, run) in sections.items():
        rows = run()
        print_table(title, rows, ms)
        write_csv(args.out / f"{name}.csv", rows)
    print(f"\nCSV in {args.out.resolve()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
