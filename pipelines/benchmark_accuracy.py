"""Benchmark section: 3-D error beside speed at every resolution, particle count and ring size,
so that no faster setting is reported without what it costs (used by ``pipelines/benchmark.py``).

Each setting tracks a studio clip from its first true state as method 3 of the paper's
experiment does (improved silhouettes, view adaptive fusion, the radius fit on the first
frame's full-size silhouettes; :func:`humantrack.jobs.experiment.track_clip`), for several seeds.
The silhouettes are extracted once at full size and down-sampled per scale. The frames per
second are those of the same runs, the radius fit not included.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from humantrack.body.kinematics import markers
from humantrack.io.sequence import Sequence
from humantrack.jobs.experiment import clip_silhouettes
from humantrack.jobs.studio import synthesize_default
from humantrack.metrics import pose_error_3d
from humantrack.render.rasterize import block_downsample
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.tracker import BodyTracker, TrackerConfig


def _run(seq: Sequence, sils: list, first: list, config: TrackerConfig, seed: int):
    """Mean 3-D error (mm) and tracking seconds (fit excluded) of one run."""
    truth = seq.ground_truth_states()[1]
    joints = seq.ground_truth_joints()[1]
    shape = seq.ground_truth_shape()
    tracker = BodyTracker(shape, seq.cameras, config, np.random.default_rng(seed))
    tracker.initialise(truth[0])
    tracker.fit_body(first)
    t0 = time.perf_counter()
    states = np.stack([tracker.step(frame).state for frame in sils])
    seconds = time.perf_counter() - t0
    error = pose_error_3d(markers(states, shape), joints[: len(states)])
    return float(error.mean()), seconds


def accuracy_rows(
    clip: str,
    frames: int | None,
    scales: tuple[int, ...],
    particles: tuple[int, ...],
    ring_points: tuple[int, ...],
    seeds: tuple[int, ...],
) -> list[dict]:
    """Mean 3-D error (mean and spread over seeds, mm) and frames per second of every setting."""
    (folder,) = synthesize_default(clips=[clip], max_frames=frames, record=False)
    seq = Sequence(folder)
    full = clip_silhouettes(seq, SilhouetteConfig(), 1, frames)
    first = full["improved_first"][0]
    rows = []
    for scale in scales:
        sils = [[block_downsample(m, scale) for m in f] for f in full["improved"]]
        for n in particles:
            for points in ring_points:
                config = TrackerConfig(
                    apf=APFConfig(particles=n), scale=scale, fusion="adaptive", ring_points=points
                )
                runs = [_run(seq, sils, first, config, seed) for seed in seeds]
                errors = [e for e, _ in runs]
                rows.append(
                    {
                        "clip": clip,
                        "frames": len(sils),
                        "scale": scale,
                        "particles": n,
                        "ring_points": points,
                        "seeds": len(seeds),
                        "mean_error_mm": statistics.mean(errors),
                        "std_over_seeds_mm": statistics.stdev(errors) if len(errors) > 1 else 0.0,
                        "fps": statistics.median(len(sils) / s for _, s in runs),
                    }
                )
    return rows
