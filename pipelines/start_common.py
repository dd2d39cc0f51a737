"""Shared pieces of the start benchmarks (``benchmark_start_rigs.py``, ``benchmark_recovery.py``):
the silhouettes ``humantrack track`` makes of a studio sequence, the settings and runs of the
track job itself, tracking in process from a state with the same tracker, the 3-D error."""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humantrack.body.kinematics import markers
from humantrack.body.shape import BodyShape
from humantrack.config import TrackConfig, find_method, load_config, parse_override
from humantrack.io.sequence import Sequence, read_shape_toml
from humantrack.io.tables import read_confidence_csv, read_states_csv
from humantrack.jobs.motion_prior import sequence_motion_prior
from humantrack.jobs.start import START_FILE, START_SHAPE
from humantrack.jobs.track import run_track
from humantrack.metrics import pose_error_3d
from humantrack.pipeline.stages import SilhouetteStage, calibrated_backgrounds, sequence_packets
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.tracking.tracker import BodyTracker


def full_silhouettes(
    seq: Sequence, stop: int, config: SilhouetteConfig | None = None
) -> list[list[np.ndarray]]:
    """The improved silhouettes (full size, bool) of frames 0..stop-1, (T, K) in camera order,
    as ``humantrack track``'s silhouette stage makes them: the backgrounds with the sequence's
    own shadow and level-set parameters (:func:`calibrated_backgrounds`) and the floor test of
    shadows on the sequence's cameras (:class:`SilhouetteStage`); ``config`` defaults to
    track's. They are not limited to the tracked person's region, which depends on the track."""
    config = SilhouetteConfig() if config is None else config
    names = seq.camera_names
    stage = SilhouetteStage(
        calibrated_backgrounds(seq, config), config, names, kinds=("improved",),
        calibrated=seq.cameras,
    )  # fmt: skip
    out = []
    for packet in sequence_packets(seq, 0, stop, truth=False):
        stage.process(packet)
        out.append([packet.data["silhouettes"][c]["improved"] for c in names])
    return out


def track_settings(
    layers: int,
    particles: int,
    seed: int,
    frames: int,
    method: str | None = None,
    overrides: list[str] = (),
) -> TrackConfig:
    """``humantrack track``'s configuration as its command line would make it:
    ``--set tracker.apf.layers=L --set tracker.apf.particles=N --seed S --frames F
    --no-record``, with ``--method`` when ``method`` is given (default: track's, method 4) and
    the ``KEY=VALUE`` ``overrides`` after those."""
    texts = [
        f"tracker.apf.layers={layers}",
        f"tracker.apf.particles={particles}",
        f"run.seed={seed}",
        f"run.max_frames={frames}",
        "output.record=false",
    ]
    items = [parse_override(t) for t in texts]
    if method is not None:
        items.append(find_method(method).overrides())
    items += [parse_override(t) for t in overrides]
    return load_config(None, items)


def without_body(folder: Path, dest: Path) -> Path:
    """``dest``: the sequence folder ``folder`` without ``groundtruth/shape.toml``, as a lab
    without the subject's measured body has it (every other entry linked, not copied; the
    ground truth stays for the errors). Made again when it exists."""
    folder, dest = Path(folder).resolve(), Path(dest)
    entries = [e for e in folder.iterdir() if e.name != "groundtruth"]
    entries += [e for e in (folder / "groundtruth").iterdir() if e.name != "shape.toml"]
    (dest / "groundtruth").mkdir(parents=True, exist_ok=True)
    for entry in entries:
        link = dest / entry.relative_to(folder)
        if link.is_symlink() or link.exists():
            link.unlink()
        os.symlink(entry, link)
    return dest


@dataclass(frozen=True)
class TrackRun:
    """What one ``humantrack track`` run gave, read back from its run folder.

    Attributes
    ----------
    errors : (T,) ndarray
        HumanEva mean marker error per frame, mm (``metrics.csv``).
    states : (T, D) ndarray
        The estimates (``poses.csv``).
    costs : (T,) ndarray
        Each estimate's fused cost.
    lost, restarted : int
        Frames marked lost, and restarts.
    start_state : (D,) ndarray
        The state the track started from (``start.toml``).
    start_shape : BodyShape or None
        The body the start made (``start_shape.toml``), None when the sequence gave it.
    start : dict
        The rest of ``start.toml`` (the automatic start's hull height, facing, ...).
    """

    errors: np.ndarray
    states: np.ndarray
    costs: np.ndarray
    lost: int
    restarted: int
    start_state: np.ndarray
    start_shape: BodyShape | None
    start: dict


def track_run(folder: Path, out: Path, config: TrackConfig) -> TrackRun:
    """Run ``humantrack track`` on the sequence ``folder`` into ``out`` (started again when it
    holds a run) and read the results back."""
    run_track(folder, out, config, force=True, console=False)
    errors = np.loadtxt(out / "metrics.csv", delimiter=",", skiprows=1, usecols=1, ndmin=1)
    confidence = read_confidence_csv(out / "poses.csv")[1]
    start = tomllib.loads((out / START_FILE).read_text(encoding="utf-8"))
    state = np.array(list(start.pop("state").values()), dtype=float)
    shape_path = out / START_SHAPE
    return TrackRun(
        errors=errors,
        states=read_states_csv(out / "poses.csv")[1],
        costs=confidence["cost"],
        lost=int(np.count_nonzero(confidence["lost"])),
        restarted=int(np.count_nonzero(confidence["restarted"])),
        start_state=state,
        start_shape=read_shape_toml(shape_path) if shape_path.is_file() else None,
        start=start,
    )


def track_from(
    seq: Sequence,
    silhouettes: list[list[np.ndarray]],
    shape: BodyShape,
    state: np.ndarray,
    config: TrackConfig,
    costs: list[float] | None = None,
) -> tuple[np.ndarray, BodyShape]:
    """Track full-size ``silhouettes`` (T, K) from ``state`` with ``shape`` in process, with
    the tracker ``humantrack track`` builds from ``config`` (its fusion, search and motion
    prior; radii fitted on frame 0 when ``config.tracker.fit_shape``), but neither the person
    region nor the lost-track restart of the track job; returns the states (T, D) and the body
    tracked (its radii fitted). ``costs``,
    when given, gets each frame's fused cost of the estimate appended."""
    prior = sequence_motion_prior(seq) if config.tracker.search.prior == "mocap" else None
    rng = np.random.default_rng(config.run.seed)
    tracker = BodyTracker(shape, seq.cameras, config.tracker, rng, prior)
    tracker.initialise(state)  # with fit_shape, the first step fits the radii
    states = []
    for masks in silhouettes:
        estimate = tracker.step(masks)
        states.append(estimate.state)
        if costs is not None:
            costs.append(estimate.cost)
    return np.stack(states), tracker.shape


def errors_of(states: np.ndarray, shape: BodyShape, truth_joints: np.ndarray) -> np.ndarray:
    """HumanEva mean marker error (mm) per frame of ``states`` (T, D) against the truth."""
    states = np.atleast_2d(states)
    return pose_error_3d(markers(states, shape), truth_joints[: len(states)])


def yaw_error_deg(a: float, b: float) -> float:
    """Angle between two yaws, degrees in [0, 180]."""
    return float(np.rad2deg(abs((a - b + np.pi) % (2 * np.pi) - np.pi)))
