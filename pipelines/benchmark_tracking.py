"""Benchmark sections on the tracker: frames per second and where the time goes, scaling with
particles, views and sequence length (used by ``pipelines/benchmark.py``)."""

from __future__ import annotations

import resource
import statistics
import time
from contextlib import ExitStack

import numpy as np
from benchmark_common import Clip, replaced, timer

import humantrack.likelihood.silhouette as silhouette_module
import humantrack.tracking.apf as apf_module
import humantrack.tracking.body_model as body_model_module
from humantrack.body.kinematics import markers
from humantrack.metrics import pose_error_3d
from humantrack.render.rasterize import block_downsample
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.tracker import TRACKER_RING_POINTS, BodyTracker, TrackerConfig

#: Wrapped library functions whose time is reported: (column, module, name).
_TIMED = (
    ("kinematics", silhouette_module, "forward_kinematics"),
    ("likelihood", body_model_module, "view_costs"),
    ("prepare", body_model_module, "prepare_silhouettes"),
    ("resample", apf_module, "systematic_resample"),
    ("diffuse", apf_module, "_diffuse"),
    ("beta", apf_module, "find_beta"),
)
#: The columns that do not overlap (``likelihood`` includes ``kinematics``); ``other`` is the
#: frame's time outside them.
_TIMED_DISJOINT = ("likelihood", "prepare", "resample", "diffuse", "beta")
#: Columns shown in milliseconds.
MS_KEYS = ("s_per_frame", *(name for name, _, _ in _TIMED), "other")


def track_timed(
    clip: Clip,
    scale: int,
    particles: int = 200,
    layers: int = 5,
    views: int = 4,
    ring_points: int = TRACKER_RING_POINTS,
    threads: bool = True,
    seed: int = 0,
    full_size: bool = True,
) -> dict:
    """Track the clip's frames once; seconds per frame in total and per part of the work.

    The first frame is tracked untimed (warm-up). ``views`` > 4 reuses the rig's cameras and
    their masks. With ``full_size`` the tracker gets full-resolution masks, as from the
    silhouette chain, and down-samples them itself (``prepare``). ``likelihood`` includes
    ``kinematics`` (it calls it); the other columns are disjoint.
    """
    k = np.arange(views) % len(clip.cameras)
    cameras = [clip.cameras[i] for i in k]
    if full_size:
        frames = [[f[i] for i in k] for f in clip.masks]
    else:
        frames = [[block_downsample(f[i], scale) for i in k] for f in clip.masks]
    config = TrackerConfig(
        apf=APFConfig(layers=layers, particles=particles),
        scale=scale,
        fit_shape=False,
        ring_points=ring_points,
        threads=threads,
    )
    tracker = BodyTracker(clip.shape, cameras, config, np.random.default_rng(seed))
    tracker.initialise(clip.states[0])
    buckets = {name: [0.0] for name, _, _ in _TIMED}
    with ExitStack() as patches:
        for name, module, attr in _TIMED:
            patches.enter_context(
                replaced(module, attr, timer(getattr(module, attr), buckets[name]))
            )
        tracker.step(frames[0])  # warm-up, untimed
        for b in buckets.values():
            b[0] = 0.0
        t0 = time.perf_counter()
        estimates = [tracker.step(silhouettes).state for silhouettes in frames[1:]]
        total = time.perf_counter() - t0
    n = len(frames) - 1
    error = pose_error_3d(markers(np.array(estimates), clip.shape), clip.joints[1 : n + 1])
    out = {"s_per_frame": total / n}
    out |= {name: b[0] / n for name, b in buckets.items()}
    out["other"] = total / n - sum(out[c] for c in _TIMED_DISJOINT)
    out["mean_error_mm"] = float(error.mean())
    return out


def median_runs(repeats: int, **kwargs) -> dict:
    """:func:`track_timed` ``repeats`` times; the median of every column."""
    runs = [track_timed(**kwargs) for _ in range(repeats)]
    return {key: statistics.median(r[key] for r in runs) for key in runs[0]}


def tracker_rows(clip: Clip, repeats: int) -> list[dict]:
    """Frames per second in the paper's configuration (5 layers x 200 particles x 4 views) at
    every scale, with 16 or 8 ring points, on all threads or one."""
    rows = []
    for scale in (4, 2, 1):
        for points in (16, 8):
            for threads in (True, False):
                r = median_runs(
                    repeats, clip=clip, scale=scale, ring_points=points, threads=threads
                )
                rows.append(
                    {
                        "scale": scale,
                        "ring_points": points,
                        "threads": "all" if threads else "1",
                        "fps": 1.0 / r["s_per_frame"],
                    }
                    | r
                )
    return rows


def scaling_rows(
    clip: Clip, repeats: int, particles: tuple[int, ...], views: tuple[int, ...], scale: int
) -> list[dict]:
    """Time per frame against particles (4 views) and views (200 particles)."""
    rows = []
    for n in particles:
        r = median_runs(repeats, clip=clip, scale=scale, particles=n)
        rows.append({"vary": "particles", "particles": n, "views": 4, "scale": scale} | r)
    for k in views:
        r = median_runs(repeats, clip=clip, scale=scale, views=k)
        rows.append({"vary": "views", "particles": 200, "views": k, "scale": scale} | r)
    return rows


def _rss_mib() -> float:
    """Resident set size of this process now, MiB (Linux ``/proc/self/statm``)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def length_rows(clip_name: str, scale: int, windows: int = 4) -> list[dict]:
    """Time per frame and memory along one long clip, the tracker in its default setting.

    Masks are read from the sequence frame by frame (the read is not timed); the frames are cut
    into ``windows`` equal runs, each reported with its time per frame and the process's
    resident and peak memory at its end: flat rows mean nothing grows with the length.
    """
    clip = Clip(clip_name, 1)
    seq = clip.sequence
    truth = seq.ground_truth_states()
    frames = [int(f) for f in truth[0]]
    config = TrackerConfig(scale=scale, fit_shape=False)
    tracker = BodyTracker(clip.shape, clip.cameras, config, np.random.default_rng(0))
    tracker.initialise(truth[1][0])
    tracker.step([seq.ground_truth_mask(c.name, frames[0]) for c in clip.cameras])  # warm-up
    bounds = np.linspace(1, len(frames), windows + 1).astype(int)
    rows = []
    for w in range(windows):
        busy = 0.0
        for t in range(bounds[w], bounds[w + 1]):
            masks = [seq.ground_truth_mask(c.name, frames[t]) for c in clip.cameras]
            t0 = time.perf_counter()
            tracker.step(masks)
            busy += time.perf_counter() - t0
        n = bounds[w + 1] - bounds[w]
        rows.append(
            {
                "frames": f"{bounds[w]}-{bounds[w + 1] - 1}",
                "s_per_frame": busy / n,
                "fps": n / busy,
                "rss_mib": _rss_mib(),
                "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            }
        )
    return rows
