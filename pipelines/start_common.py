"""Shared pieces of the start benchmarks (``benchmark_start_rigs.py``, ``benchmark_recovery.py``):
full-size silhouettes of a studio sequence, tracking from a state, the 3-D error."""

from __future__ import annotations

import numpy as np

from humantrack.body.kinematics import markers
from humantrack.body.shape import BodyShape
from humantrack.io.sequence import Sequence
from humantrack.metrics import pose_error_3d
from humantrack.pipeline.stages import sequence_backgrounds
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.floor_shadow import floor_shadow_test, improved_silhouettes
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.tracker import BodyTracker, TrackerConfig


def full_silhouettes(seq: Sequence, stop: int) -> list[list[np.ndarray]]:
    """The improved silhouettes (full size, bool, with the floor test of shadows) of frames
    0..stop-1, (T, K) in camera order."""
    config = SilhouetteConfig()
    backgrounds = sequence_backgrounds(seq, config)
    test = floor_shadow_test(seq.cameras, config)
    names = seq.camera_names
    out = []
    for frame in seq.frames(0, stop):
        views = improved_silhouettes(
            [frame.images[c] for c in names], [backgrounds[c] for c in names], config, test
        )
        out.append([v.silhouette for v in views])
    return out


def track_from(
    seq: Sequence,
    silhouettes: list[list[np.ndarray]],
    shape: BodyShape,
    state: np.ndarray,
    seed: int,
    apf: APFConfig,
    scale: int,
    costs: list[float] | None = None,
) -> np.ndarray:
    """Track full-size ``silhouettes`` (T, K) from ``state`` with ``shape`` (radii fitted on
    frame 0, equal fusion); returns the states (T, D). ``costs``, when given, gets each
    frame's fused cost of the estimate (eq. 7) appended."""
    config = TrackerConfig(apf=apf, scale=scale, fusion="equal")
    tracker = BodyTracker(shape, seq.cameras, config, np.random.default_rng(seed))
    tracker.initialise(state)
    states = []
    for masks in silhouettes:
        estimate = tracker.step(masks)
        states.append(estimate.state)
        if costs is not None:
            costs.append(estimate.cost)
    return np.stack(states)


def errors_of(states: np.ndarray, shape: BodyShape, truth_joints: np.ndarray) -> np.ndarray:
    """HumanEva mean marker error (mm) per frame of ``states`` (T, D) against the truth."""
    states = np.atleast_2d(states)
    return pose_error_3d(markers(states, shape), truth_joints[: len(states)])


def yaw_error_deg(a: float, b: float) -> float:
    """Angle between two yaws, degrees in [0, 180]."""
    return float(np.rad2deg(abs((a - b + np.pi) % (2 * np.pi) - np.pi)))
