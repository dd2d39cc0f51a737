"""``humantrack track`` and ``humantrack evaluate``: track a sequence folder into a run folder.

The job streams the sequence (docs/sequence-format.md) frame by frame through the runner:
reader, silhouette stage (improved chain by default, or the baseline), body tracker (started at
the ground-truth state of the first frame, at the state fitted to ``init_joints.csv``, or at
the state :mod:`humantrack.tracking.auto_start` finds in frame 0's silhouettes: see
:mod:`humantrack.jobs.start`), pose errors when ground truth exists, and sinks:
the Rerun recording and the run folder's tables and checkpoints. Nothing is kept per frame, so
memory does not grow with the sequence length. With ``run.overlap`` the next frames are decoded
and their silhouettes extracted in a worker thread, and the recording is written in another
(:mod:`humantrack.pipeline.prefetch`); the results are the same.

Run folder
----------
``config.toml``
    The resolved configuration (every setting, as run).
``run.toml``
    The sequence it tracked, the frames, the method, the settings' fingerprint, whether the
    run is complete, and the start (``start``, ``start_warnings``).
``joints.csv``, ``poses.csv``, ``views.csv``, ``metrics.csv``, ``joints.trc``
    Results (see :mod:`humantrack.pipeline.tables`).
``checkpoint.npz``
    Filter state for ``--resume`` (:mod:`humantrack.pipeline.checkpoint`).
``start.toml``, ``start_shape.toml``
    The start (:mod:`humantrack.jobs.start`): which and why, its warnings, the state and what
    the start measured; when the sequence has no ``groundtruth/shape.toml``, the body it
    started with (read back by ``--resume``).
``track.log``
    Every log line of every (resumed) run.
``track.rrd``
    The recording; a resumed run writes ``track.from<NNNNNN>.rrd`` beside it with the same
    recording id, so ``rerun track.rrd track.from*.rrd`` opens them as one recording.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack import __version__
from humantrack.body.shape import BodyShape
from humantrack.config import OutputSettings, TrackConfig, config_to_toml
from humantrack.errors import InputError
from humantrack.fileio import atomic_write_text
from humantrack.io import toml_write
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.io.sequence import read_shape_toml, write_shape_toml
from humantrack.jobs.motion_prior import sequence_motion_prior
from humantrack.jobs.run_dir import (
    check_out_dir,
    clear_run_files,
    no_checkpoint,
    previous_run_files,
)
from humantrack.jobs.start import (
    START_SHAPE,
    StartChoice,
    choose_start,
    find_auto,
    first_masks,
    log_start,
    lost_track_restart,
    read_start_summary,
    write_start,
)
from humantrack.jobs.track_checks import (
    check_baseline_deltas,
    check_calibration,
    check_resume,
    check_truth,
)
from humantrack.pipeline.checkpoint import Checkpoint, fingerprint, load_checkpoint
from humantrack.pipeline.prefetch import BackgroundSink, kernels_may_overlap
from humantrack.pipeline.region_stage import PersonRegionStage
from humantrack.pipeline.runner import FramePacket, RunContext, Runner
from humantrack.pipeline.stages import (
    ModelRenderStage,
    PoseErrorStage,
    SilhouetteStage,
    TrackerStage,
    calibrated_backgrounds,
    sequence_packets,
)
from humantrack.pipeline.tables import (
    JOINT_DECIMALS,
    RunTables,
    write_trc,
)
from humantrack.progress import LOGGER_NAME, run_logging
from humantrack.record.rerun_sink import TRACK_SERIES, RerunSink
from humantrack.record.run_folder import RunFolderSink
from humantrack.silhouette.delta import calibrate_baseline_delta
from humantrack.tracking.tracker import BodyTracker

__all__ = ["TrackInputs", "TrackResult", "open_track_inputs", "run_track"]

log = logging.getLogger(LOGGER_NAME)


@dataclass
class TrackInputs:
    """A sequence checked for tracking: the folder, the body shape and the starting state.

    Attributes
    ----------
    sequence : SequenceFolder
    shape : BodyShape or None
        The body: ``groundtruth/shape.toml``, or the one measured from ``init_joints.csv``;
        None when an automatic start makes it from the silhouettes.
    initial_state : (D,) ndarray or None
        The starting state; None when the start is automatic (found when tracking begins).
    has_truth_joints : bool
    n_frames : int
        Frames to track.
    start : StartChoice
        The start (:func:`humantrack.jobs.start.choose_start`).
    """

    sequence: SequenceFolder
    shape: BodyShape | None
    initial_state: np.ndarray | None
    has_truth_joints: bool
    n_frames: int
    start: StartChoice


@dataclass(frozen=True)
class TrackResult:
    """What a call of :func:`run_track` did.

    Attributes
    ----------
    out_dir : Path
    start : int
        First frame tracked by this call (0, or where a resumed run continued).
    frames : int
        Frames in the results (the run's length).
    seconds : float
        Wall time of this call's tracking.
    recording : Path or None
    mean_error_3d_mm : float or None
        Mean 3-D error over the run's frames (None without ground truth).
    stage_seconds : dict of str to float
        Wall time of this call's steps: ``"backgrounds"`` and ``"start"`` before the first
        frame, then the runner's stages, ``"source"`` (decoding) and sinks
        (:class:`~humantrack.pipeline.runner.RunSummary`).
    """

    out_dir: Path
    start: int
    frames: int
    seconds: float
    recording: Path | None
    mean_error_3d_mm: float | None
    stage_seconds: dict[str, float] = field(default_factory=dict)


def open_track_inputs(sequence_dir: str | Path, config: TrackConfig) -> TrackInputs:
    """Open and check a sequence for tracking, before any long work.

    The start is chosen here (:func:`humantrack.jobs.start.choose_start`; a start from
    ``init_joints.csv`` is fitted here too); an automatic start runs on frame 0's silhouettes
    when tracking begins (:func:`run_track`).

    Raises
    ------
    SequenceError
        The folder does not follow the sequence format, or has a starting state but no body
        shape.
    InputError
        ``init_joints.csv`` cannot start the track (its message names the file and the value).
    """
    seq = SequenceFolder(sequence_dir, working_size=config.run.working_size)
    n = seq.n_frames if config.run.max_frames == 0 else min(config.run.max_frames, seq.n_frames)
    check_calibration(seq)
    check_baseline_deltas(seq, config)
    truth_joints = check_truth(seq, n)
    choice = choose_start(seq, config)
    return TrackInputs(seq, choice.shape, choice.state, truth_joints, n, choice)


def _fingerprint(seq: SequenceFolder, config: TrackConfig) -> str:
    settings = replace(config, run=replace(config.run, max_frames=0, overlap=True))
    return fingerprint(config_to_toml(settings), str(seq.root.resolve()), str(seq.n_frames))


def _write_run_info(
    out: Path, seq: SequenceFolder, config: TrackConfig, n: int, fp: str, done: int
):
    info = {
        "humantrack": __version__,
        "sequence": str(seq.root.resolve()),
        "name": seq.info.name,
        "fps": seq.info.fps,
        "frames": n,
        "working_size": config.run.working_size,
        "frames_done": done,
        "complete": done >= n,
        "method": config.method,
        "seed": config.run.seed,
        "fingerprint": fp,
        **read_start_summary(out),
    }
    atomic_write_text(out / "run.toml", toml_write.dumps(info))


def _baseline_deltas(seq: SequenceFolder, config: TrackConfig, backgrounds) -> tuple | None:
    if config.run.silhouettes != "baseline" or not config.run.calibrate_baseline_delta:
        return None
    if seq.ground_truth_mask(seq.camera_names[0], 0, "shadows") is None:
        return None
    deltas = calibrate_baseline_delta(seq, backgrounds)
    log.info("baseline log10 delta per camera, from the true shadows: %s", deltas)
    return deltas


def run_track(
    sequence_dir: str | Path,
    out_dir: str | Path,
    config: TrackConfig,
    resume: bool = False,
    force: bool = False,
    progress: Callable[[str, int, int], None] | None = None,
    on_frame: Callable[[FramePacket], None] | None = None,
    recorder: RerunSink | None = None,
    console: bool = True,
) -> TrackResult:
    """Track a sequence folder into ``out_dir`` (see the module notes).

    Parameters
    ----------
    sequence_dir, out_dir : str or Path
    config : TrackConfig
        Resolved settings (:func:`humantrack.config.load_config`).
    resume : bool
        Continue the run in ``out_dir`` from its checkpoint (same settings; ``max_frames`` may
        differ). The results equal those of an uninterrupted run.
    force : bool
        Start again in a folder that holds a previous run.
    progress : callable, optional
        ``progress(label, done, total)`` after every frame.
    on_frame : callable, optional
        Called with every finished packet (after the sinks).
    recorder : RerunSink, optional
        Record to this sink instead of ``out_dir/track.rrd`` (the demo shares one).
    console : bool
        Also log to standard error (the log file is always written).
    """
    out = Path(out_dir)
    seq_root = Path(sequence_dir)
    check_out_dir(out, seq_root)
    inputs = open_track_inputs(sequence_dir, config)
    seq, n = inputs.sequence, inputs.n_frames
    fp = _fingerprint(seq, config)
    ckpt_path = out / "checkpoint.npz"
    checkpoint = None
    if resume:
        if not ckpt_path.is_file():
            raise no_checkpoint(out, ckpt_path)
        checkpoint = load_checkpoint(ckpt_path)
        if checkpoint.fingerprint != fp:
            raise InputError(
                "cannot resume: this run folder was tracked with other settings or another "
                "sequence (its config.toml and run.toml say which); resume with those, or start "
                "again with --force",
                path=ckpt_path,
            )
        check_resume(out, seq, checkpoint, n, inputs.has_truth_joints, ckpt_path)
    elif not force and previous_run_files(out):
        raise InputError(
            "the folder holds a previous run: pass --resume to continue it or --force to start "
            "again",
            path=out,
        )
    elif force:
        clear_run_files(out)
    start = 0 if checkpoint is None else checkpoint.next_frame
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(
        out / "config.toml",
        config_to_toml(config, header=f"resolved configuration of {seq.root.resolve()}"),
    )
    t0 = time.perf_counter()
    with run_logging(out / "track.log", config.output.log_level, console=console):
        _write_run_info(out, seq, config, n, fp, start)
        log.info(
            "track %s: frames %d-%d of %d, %d views, method %s, seed %d",
            seq.root, start, n - 1, seq.n_frames, len(seq.cameras), config.method, config.run.seed,
        )  # fmt: skip
        recording, timings = None, {}
        if start < n:
            recording = _track_frames(
                inputs, out, config, checkpoint, fp, start, progress, on_frame, recorder, timings
            )
        tables_done = _finish(out, seq, config, n, fp, inputs.has_truth_joints)
        seconds = time.perf_counter() - t0
        log.info("%d frames tracked in %.1f s; results in %s", n - start, seconds, out)
    return TrackResult(out, start, n, seconds, recording, tables_done, timings)


def _track_frames(
    inputs, out, config, checkpoint, fp, start, progress, on_frame, recorder, timings
):
    """Stream frames ``start`` to ``inputs.n_frames - 1`` through the silhouette, person
    region, tracker and pose-error stages (and the outline when recording) into the run
    folder's tables and checkpoint and the recording; returns the recording's path (None when
    not recording) and fills ``timings`` (:attr:`TrackResult.stage_seconds`)."""
    seq, n, out_cfg = inputs.sequence, inputs.n_frames, config.output
    names = list(seq.camera_names)
    for cam, (full, work) in seq.working_sizes().items():
        log.info("camera %s: frames %dx%d, working size %dx%d", cam, *full, *work)
    t0 = time.perf_counter()
    backgrounds = calibrated_backgrounds(seq, config.silhouette, log=log.info, progress=progress)
    deltas = _baseline_deltas(seq, config, backgrounds)
    timings["backgrounds"] = time.perf_counter() - t0
    silhouettes = SilhouetteStage(
        backgrounds, config.silhouette, names, deltas, (config.run.silhouettes,), seq.cameras
    )
    t0 = time.perf_counter()
    tracker = _start_tracker(inputs, silhouettes, config, checkpoint, out, start, fp)
    timings["start"] = time.perf_counter() - t0
    record = recorder is not None or out_cfg.record
    overlap = config.run.overlap and kernels_may_overlap()
    if config.run.overlap and not overlap:
        log.info("run.overlap: Numba's workqueue threading layer runs kernels in one thread only")
    region = PersonRegionStage(
        tracker, seq.cameras, config.run.silhouettes, config.region, config.tracker.ring_points
    )
    stages = [
        silhouettes,
        region,
        TrackerStage(
            tracker,
            names,
            config.run.silhouettes,
            record and out_cfg.record_particles,
            lost_track_restart(seq, tracker, config) if config.tracker.restart_lost else None,
        ),
        PoseErrorStage(seq.cameras, decimals=JOINT_DECIMALS),
    ]
    sinks = []
    recording = None
    if record:
        outline = ModelRenderStage(
            tracker.shape,
            seq.cameras,
            out_cfg.outline_scale,
            "est_state",
            "est_labels",
            ring_points=config.tracker.ring_points,
        )
        stages.append(outline)
        if recorder is None:
            recording = out / ("track.rrd" if start == 0 else f"track.from{start:06d}.rrd")
            full = seq.full_cameras if out_cfg.record_full_frames and out_cfg.record_images else ()
            recorder = _track_recorder(recording, seq.info.name, fp, out_cfg, full)
        else:
            recording = recorder.path
        sinks.append(BackgroundSink(recorder) if overlap else recorder)
    tables = RunTables(out, names, inputs.has_truth_joints)
    sinks.append(
        RunFolderSink(
            tables,
            out / "checkpoint.npz",
            tracker.state_dict,
            fp,
            every=out_cfg.checkpoint_every,
            last_frame=n - 1,
            sizes=None if checkpoint is None else checkpoint.table_sizes,
            on_checkpoint=lambda done: _write_run_info(out, seq, config, n, fp, done),
        )
    )
    radii = tracker.shape.cone_table().radii.mean(axis=(1, 2))
    context = RunContext(
        seq.info.name, seq.cameras, seq.info.fps, n, info={"part_radii": radii, "config": config}
    )

    removed_total: dict[str, int] = {}

    def step(packet: FramePacket) -> None:
        err = packet.data.get("scalars", {}).get("error_3d_mm")
        log.debug("frame %d: 3-D error %s mm", packet.index, "-" if err is None else f"{err:.1f}")
        removed = packet.data.get("agreement_removed")
        if removed:
            log.debug("frame %d: the views' agreement removed %s foreground pixels", packet.index,
                      ", ".join(f"{cam} {lost}" for cam, lost in removed.items()))  # fmt: skip
            for cam, lost in removed.items():
                removed_total[cam] = removed_total.get(cam, 0) + int(lost)
        est = packet.data["estimate"]
        if est.lost:
            log.warning(
                "frame %d: track lost (cost %.3f, explained share %.3f)",
                packet.index, est.cost, est.explained_share,
            )  # fmt: skip
        if packet.data.get("restart_rejected"):
            log.warning("frame %d: the restart explained the frame no better; kept the track",
                        packet.index)  # fmt: skip
        if progress is not None:
            progress("tracked", packet.index + 1, n)
        if on_frame is not None:
            on_frame(packet)

    packets = sequence_packets(seq, start, n, full_frames=record and bool(recorder.full_cameras))
    ahead = 1 if overlap else 0  # decoding and silhouettes ahead; the region reads the track
    summary = Runner(context, packets, stages, sinks, ahead=ahead).run(on_frame=step)
    timings.update(summary.stage_seconds)
    if removed_total:
        log.info("the views' agreement removed, over the frames tracked: %s foreground pixels",
                 ", ".join(f"{cam} {lost}" for cam, lost in removed_total.items()))  # fmt: skip
    log.info(
        "seconds per step: %s",
        ", ".join(f"{k} {v:.1f}" for k, v in timings.items() if v >= 0.05),
    )
    return recording


def _start_tracker(
    inputs: TrackInputs,
    silhouettes: SilhouetteStage,
    config: TrackConfig,
    checkpoint: Checkpoint | None,
    out: Path,
    start: int,
    fp: str,
) -> BodyTracker:
    """The body tracker at its start (:mod:`humantrack.jobs.start`: the ground-truth state,
    the fit to ``init_joints.csv`` or the automatic start, with the radii fitted on frame 0 when
    ``tracker.fit_shape``; the choice logged and written to ``start.toml`` and ``run.toml``),
    or restored from ``checkpoint`` (a resumed run, which continues after frame ``start - 1``)."""
    seq = inputs.sequence
    shape, state, first, choice = inputs.shape, inputs.initial_state, None, inputs.start
    if checkpoint is None:
        if choice.kind == "auto" or config.tracker.fit_shape:
            first = first_masks(seq, silhouettes, config.run.silhouettes, config.region.agreement)
        if choice.kind == "auto":
            find_auto(choice, seq, first, config, silhouettes)
            state, shape = choice.state, choice.shape
        log_start(choice)
        write_start(out, choice)
        _write_run_info(out, seq, config, inputs.n_frames, fp, start)
    elif shape is None:
        shape = read_shape_toml(out / START_SHAPE)
    rng = np.random.default_rng(config.run.seed)
    prior = sequence_motion_prior(seq) if config.tracker.search.prior == "mocap" else None
    tracker = BodyTracker(shape, seq.cameras, config.tracker, rng, prior)
    if checkpoint is None:
        tracker.initialise(state)
        if config.tracker.fit_shape:
            _fit_body(tracker, first, out)
    else:
        try:
            tracker.load_state_dict(checkpoint.tracker)
        except (ValueError, TypeError, KeyError) as exc:
            raise InputError(
                f"cannot resume: the checkpoint's filter state does not fit this run ({exc})",
                path=out / "checkpoint.npz",
            ) from None
        log.info("resuming from the checkpoint after frame %d", start - 1)
    return tracker


def _track_recorder(
    recording: Path, name: str, fp: str, out_cfg: OutputSettings, full_cameras=()
) -> RerunSink:
    """The run's own Rerun recording at ``recording``, with the recording id
    ``<sequence name>-<fingerprint>`` that a resumed run shares (and the full-size frames of
    ``full_cameras``: ``output.record_full_frames``)."""
    return RerunSink(
        recording,
        application_id="humantrack-track",
        jpeg_quality=out_cfg.jpeg_quality,
        series=TRACK_SERIES,
        record_images=out_cfg.record_images,
        record_silhouettes=out_cfg.record_silhouettes,
        recording_id=f"{name}-{fp}",
        masks_as_png=True,
        silhouette_stages=out_cfg.silhouette_stages,
        part_frames=out_cfg.recording_part_frames,
        full_cameras=full_cameras,
    )


def _fit_body(tracker: BodyTracker, masks: list[np.ndarray], out: Path) -> None:
    """Fit the body's radii on frame 0's full-size silhouettes; write ``shape.toml``."""
    fit = tracker.fit_body(masks)
    write_shape_toml(out / "shape.toml", fit.shape)
    log.info(
        "body radii fitted on frame 0: cost %.4f -> %.4f; factors %s",
        fit.cost_before, fit.cost_after,
        ", ".join(f"{k} {v:.2f}" for k, v in fit.factors.items()),
    )  # fmt: skip


def _finish(out: Path, seq, config, n: int, fp: str, with_truth: bool) -> float | None:
    """After the last frame: the TRC, the run info; returns the mean 3-D error."""
    write_trc(out / "joints.trc", out / "joints.csv", seq.info.fps, axes=config.output.trc_axes)
    _write_run_info(out, seq, config, n, fp, n)
    if not with_truth:
        return None
    errors = pd.read_csv(out / "metrics.csv")["error_3d_mm"]
    log.info(
        "mean 3-D error %.1f mm (std %.1f) over %d frames", errors.mean(), errors.std(ddof=0), n
    )
    return float(errors.mean())
