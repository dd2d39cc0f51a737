"""Stages and sources for the runner that are plain compositions of library functions.

Each stage documents the ``packet.data`` entries it reads and adds.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from humantrack.body.kinematics import forward_kinematics, markers, part_endpoints
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.io.retarget import RetargetResult
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.io.truth_frames import frame_rows
from humantrack.metrics import pose_error_2d, pose_error_3d, segmentation_scores
from humantrack.pipeline.runner import FramePacket
from humantrack.pipeline.trial_backgrounds import (
    open_other_trials,
    sampled_frames,
    session_background,
)
from humantrack.render.rasterize import RING_POINTS, block_downsample, render_labels
from humantrack.silhouette.calibrate import calibrate_sequence
from humantrack.silhouette.chain import ViewBackground, baseline_silhouette
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.floor_shadow import floor_shadow_test, improved_with_refuted
from humantrack.silhouette.plate_free import (
    background_without_plates,
    sample_indices,
)
from humantrack.tracking.tracker import BodyTracker

__all__ = [
    "block_downsample",
    "ModelRenderStage",
    "ModelOverlapStage",
    "SilhouetteStage",
    "TrackerStage",
    "PoseErrorStage",
    "LayerSnapshot",
    "pose_errors",
    "sequence_backgrounds",
    "calibrated_backgrounds",
    "ground_truth_packets",
    "sequence_packets",
]


def ground_truth_packets(result: RetargetResult, stop: int | None = None) -> Iterator[FramePacket]:
    """Packets carrying a retargeted clip's truth: ``gt_markers`` (15, 3) and ``gt_state`` (D,)."""
    n = len(result.states) if stop is None else min(stop, len(result.states))
    for t in range(n):
        yield FramePacket(
            index=t, data={"gt_markers": result.markers[t], "gt_state": result.states[t]}
        )


def sequence_packets(
    sequence: SequenceFolder,
    start: int = 0,
    stop: int | None = None,
    truth: bool = True,
    full_frames: bool = False,
) -> Iterator[FramePacket]:
    """Packets of a sequence folder, streamed: the images of every camera at the working size
    and, with ``truth``, whatever ground truth the folder has: ``gt_markers`` (15, 3),
    ``gt_state`` (D,), ``gt_masks`` and ``gt_shadows`` (camera name to (H, W) bool).
    Ground-truth rows are found by their ``frame`` column (:mod:`humantrack.io.truth_frames`).

    With ``full_frames``, ``full_images`` too: camera name to the frame at the file's own size,
    (H, W, 3) uint8, for the cameras whose working size is smaller
    (:meth:`~humantrack.io.sequence.Sequence.frames_with_full`, each frame decoded once; the
    entry is left out when no camera's frames are reduced). Only a recording reads it."""
    joints = sequence.ground_truth_joints() if truth else None
    states = sequence.ground_truth_states() if truth else None
    joint_rows = {} if joints is None else frame_rows(joints[0])
    state_rows = {} if states is None else frame_rows(states[0])
    frames = sequence.frames_with_full if full_frames else sequence.frames
    for frame in frames(start, stop):
        packet = FramePacket(index=frame.index, images=frame.images)
        if frame.full_images:
            packet.data["full_images"] = frame.full_images
        if frame.index in joint_rows:  # matched by the frame column, not the row position
            packet.data["gt_markers"] = joints[1][joint_rows[frame.index]]
        if frame.index in state_rows:
            packet.data["gt_state"] = states[1][state_rows[frame.index]]
        if truth:
            for kind, key in (("masks", "gt_masks"), ("shadows", "gt_shadows")):
                masks = {}
                for cam in sequence.camera_names:
                    mask = sequence.ground_truth_mask(cam, frame.index, kind)
                    if mask is not None:
                        masks[cam] = mask
                if masks:
                    packet.data[key] = masks
        yield packet


class ModelRenderStage:
    """Render the body model at a state into every view.

    Reads ``packet.data[state_key]`` (D,); adds ``model_labels``: camera name to (h, w) uint8
    part labels at 1/``scale`` resolution, and ``scalars["model_pixels/<cam>"]``.

    Parameters
    ----------
    shape : BodyShape
    cameras : sequence of Camera
    scale : {1, 2, 4}
    state_key : str
        Which state to render (``"gt_state"``, or ``"est_state"`` for the tracker's estimate).
    out_key : str
        Where the labels go (``"model_labels"``; with another key, e.g. ``"est_labels"``, no
        pixel counts are added).
    ring_points : int
        Samples per cone end ring (the tracker's setting, to draw what it scored).
    """

    def __init__(
        self,
        shape: BodyShape,
        cameras: Sequence[Camera],
        scale: int = 2,
        state_key: str = "gt_state",
        out_key: str = "model_labels",
        ring_points: int = RING_POINTS,
    ) -> None:
        self.ring_points = ring_points
        self.shape = shape
        self.cameras = list(cameras)
        self.scale = scale
        self.state_key = state_key
        self.out_key = out_key

    def process(self, packet: FramePacket) -> None:
        state = np.asarray(packet.data[self.state_key])
        labels = {}
        scalars = packet.data.setdefault("scalars", {})
        for cam in self.cameras:
            labels[cam.name] = render_labels(state, self.shape, cam, self.scale, self.ring_points)[
                0
            ]
            if self.out_key == "model_labels":
                scalars[f"model_pixels/{cam.name}"] = float(np.count_nonzero(labels[cam.name]))
        packet.data[self.out_key] = labels


class ModelOverlapStage:
    """How well the body model at a state covers the true person: IoU per view.

    Reads ``model_labels`` (from :class:`ModelRenderStage`, at 1/``scale``) and ``gt_masks``;
    adds ``scalars["model_iou/<cam>"]``, the intersection over union of the two silhouettes.
    With the retargeted ground-truth state this is the best overlap the tracker's model can
    reach on the studio's person: the silhouette floor of model mismatch.
    """

    def __init__(self, scale: int = 2) -> None:
        self.scale = scale

    def process(self, packet: FramePacket) -> None:
        labels = packet.data.get("model_labels", {})
        truth = packet.data.get("gt_masks", {})
        scalars = packet.data.setdefault("scalars", {})
        for cam, lab in labels.items():
            if cam in truth:
                gt = block_downsample(truth[cam], self.scale)
                model = lab > 0
                union = np.count_nonzero(model | gt)
                inter = np.count_nonzero(model & gt)
                scalars[f"model_iou/{cam}"] = inter / union if union else 1.0


def sequence_backgrounds(
    sequence: SequenceFolder,
    config: SilhouetteConfig,
    log: Callable[[str], None] | None = None,
    *,
    plates: bool = True,
    progress: Callable[[str, int, int], None] | None = None,
) -> dict[str, ViewBackground]:
    """A background per camera: from its plates, else from the sequence's own frames.

    Without plates (or with ``plates=False``, which ignores them, to measure the plate-free
    chain where plates exist) the background is ``config.background.without_plates`` of the
    frames at :func:`~humantrack.silhouette.plate_free.sample_indices`
    (:mod:`humantrack.silhouette.plate_free`); its ``unknown`` mask, the pixels the person
    never uncovered, is on the returned :class:`ViewBackground`.

    Parameters
    ----------
    sequence : Sequence
    config : SilhouetteConfig
    log : callable, optional
        Hears one line per camera: which background it got, and for a plate-free one what
        the estimate did (unknown share included).
    plates : bool
        Use the plates where there are some (default).
    progress : callable, optional
        ``progress(label, done, total)`` while a plate-free background is estimated, labelled
        ``"background <camera>"``.

    Returns
    -------
    dict of camera name to ViewBackground
    """
    out = {}
    others = None
    for cam in sequence.camera_names:
        source = sequence.background(cam) if plates else None
        if source is not None and source.n_frames > 0:
            out[cam] = ViewBackground.from_plates((img for _, img in source.frames()), config)
            if log is not None:
                log(f"camera {cam}: background from {source.n_frames} background plates")
            continue
        if config.background.other_trials and config.background.without_plates == "masked median":
            if others is None:
                others = open_other_trials(sequence, config.background.other_trials)
            estimate = session_background(sequence, others, cam, config, progress=progress)
        else:
            indices = sample_indices(sequence.n_frames, config.background)
            frames = sampled_frames(sequence.sources[cam], indices)
            estimate = background_without_plates(
                frames, config, progress=progress, label=f"background {cam}"
            )
        if log is not None:
            why = "no background plates" if plates else "plates ignored"
            log(f"camera {cam}: {why}; {estimate.summary()}")
        out[cam] = estimate.view()
    return out


def calibrated_backgrounds(
    sequence: SequenceFolder,
    config: SilhouetteConfig,
    log: Callable[[str], None] | None = None,
    *,
    progress: Callable[[str, int, int], None] | None = None,
) -> dict[str, ViewBackground]:
    """The backgrounds ``humantrack track``'s silhouette stage works with: one per camera
    (:func:`sequence_backgrounds`, from the plates or the frames), each with the sequence's own
    shadow and level-set parameters attached where ``config.calibration`` asks for them
    (:func:`~humantrack.silhouette.calibrate.calibrate_sequence`; with every parameter fixed,
    the backgrounds as they are).

    Parameters
    ----------
    sequence : Sequence
    config : SilhouetteConfig
    log, progress : callable, optional
        As for :func:`sequence_backgrounds`.

    Returns
    -------
    dict of camera name to ViewBackground
    """
    backgrounds = sequence_backgrounds(sequence, config, log=log, progress=progress)
    return calibrate_sequence(sequence, backgrounds, config)


class SilhouetteStage:
    """Extract the baseline and improved silhouettes of every view (paper section 2.2).

    Reads ``packet.images``; adds ``silhouettes``: camera name to a dict with ``baseline``,
    ``eq5``, ``shadow``, ``shadow_free`` and ``improved`` (H, W) bool masks and ``contours``
    (the level set's polylines), and ``unknown`` (H, W) bool where the camera's background is
    not known (a plate-free background's pixels the person never uncovered; only then). With
    ``gt_masks`` in the packet it adds
    ``scalars["F/<stage>/<cam>"]``, the F-measure of each stage.

    Parameters
    ----------
    backgrounds : dict of camera name to ViewBackground
    config : SilhouetteConfig
    cameras : sequence of str
        Camera order (index i takes the i-th baseline delta).
    baseline_deltas : sequence of float, optional
        log10 delta of the baseline per camera (default: from the config).
    kinds : sequence of {"baseline", "improved"}
        Which chains to run (default both); the entries of the other are left out.
    calibrated : sequence of Camera, optional
        The cameras (in ``cameras``' order, at the frames' size). With them, and
        ``config.floor.enabled`` on a rig of three cameras or more, the improved chain takes
        from eq. 6's shadow what the other views refute
        (:mod:`humantrack.silhouette.floor_shadow`); the masks then include ``floor_refuted``
        (the pixels taken back) and ``scalars["floor_refuted/<cam>"]`` counts them.
    """

    def __init__(
        self,
        backgrounds: dict[str, ViewBackground],
        config: SilhouetteConfig,
        cameras: Sequence[str],
        baseline_deltas: Sequence[float] | None = None,
        kinds: Sequence[str] = ("baseline", "improved"),
        calibrated: Sequence[Camera] | None = None,
    ) -> None:
        unknown = [k for k in kinds if k not in ("baseline", "improved")]
        if unknown or not kinds:
            raise InputError(f"kinds: expected some of 'baseline', 'improved', got {kinds}")
        self.backgrounds = backgrounds
        self.config = config
        self.cameras = list(cameras)
        self.deltas = None if baseline_deltas is None else list(baseline_deltas)
        self.kinds = tuple(kinds)
        self.floor_test = None
        if calibrated is not None and "improved" in self.kinds:
            self.floor_test = floor_shadow_test(list(calibrated), config)

    def process(self, packet: FramePacket) -> None:
        out = {}
        scalars = packet.data.setdefault("scalars", {})
        truth = packet.data.get("gt_masks", {})
        improved = refuted = None
        if "improved" in self.kinds:
            improved, refuted = improved_with_refuted(
                [packet.images[c] for c in self.cameras],
                [self.backgrounds[c] for c in self.cameras],
                self.config,
                self.floor_test,
            )
        for k, cam in enumerate(self.cameras):
            image = packet.images[cam]
            bg = self.backgrounds[cam]
            delta = None if self.deltas is None else self.deltas[k]
            masks: dict = {}
            if "baseline" in self.kinds:
                base = baseline_silhouette(image, bg, self.config, k, log10_delta=delta)
                masks["baseline"] = base.silhouette
            if improved is not None:
                imp = improved[k]
                masks |= {
                    "eq5": imp.foreground,
                    "shadow": imp.shadow,
                    "shadow_free": imp.shadow_free,
                    "improved": imp.silhouette,
                    "contours": imp.levelset.contours,
                }
            if refuted is not None:
                masks["floor_refuted"] = refuted[k]
                scalars[f"floor_refuted/{cam}"] = float(np.count_nonzero(refuted[k]))
            if bg.unknown is not None:
                masks["unknown"] = bg.unknown
            if cam in truth:
                for stage in ("baseline", "eq5", "shadow_free", "improved"):
                    if stage in masks:
                        f = segmentation_scores(masks[stage], truth[cam]).f_measure
                        scalars[f"F/{stage}/{cam}"] = f
            out[cam] = masks
        packet.data["silhouettes"] = out


@dataclass(frozen=True)
class LayerSnapshot:
    """One annealing layer of one frame, for recording.

    Attributes
    ----------
    layer : int
        m, from M (first, widest) down to 1.
    roots : (N, 3) ndarray
        Root (pelvis) positions of the particles, world mm.
    weights : (N,) ndarray
        Normalised weights (they sum to 1).
    beta : float
        Annealing exponent of the layer.
    """

    layer: int
    roots: np.ndarray
    weights: np.ndarray
    beta: float


class TrackerStage:
    """Track one frame with a :class:`~humantrack.tracking.tracker.BodyTracker`.

    Reads ``silhouettes[cam][kind]`` (full-resolution bool masks, from
    :class:`SilhouetteStage`) and, when the tracker's ``config.edge_weight > 0``, the frame's
    images ``packet.images[cam]`` (for the edge term); adds ``estimate`` (the
    :class:`~humantrack.tracking.tracker.FrameEstimate`), ``est_state`` (D,), ``est_markers``
    (15, 3) mm, ``est_parts`` (15, 2, 3) mm (proximal and distal end of every part),
    ``scalars["theta/<cam>"]``, ``scalars["view_cost/<cam>"]``, the frame's confidence
    ``scalars["confidence/<cost, explained, lost, restarted>"]`` (docs/confidence.md) and
    ``restarted`` (bool), and with ``record_layers`` ``layers``: a list of
    :class:`LayerSnapshot`, layer M first.

    When the estimate says the track is lost (``FrameEstimate.lost``) and ``on_lost`` is
    given, ``on_lost(frame, silhouettes)`` (the frame's full-size masks in camera order)
    may return a state to restart from: the tracker restarts there
    (``BodyTracker.restart``) and tracks the frame again. The restart is kept only when
    its estimate's mean per-view cost is lower than the lost estimate's; otherwise the
    tracker is put back as it was, holds off (``BodyTracker.hold_off``) and the packet gets
    ``restart_rejected = True``.

    Parameters
    ----------
    tracker : BodyTracker
        Initialised (or restored from a checkpoint) before the first frame.
    cameras : sequence of str
        Camera order of the tracker.
    kind : {"baseline", "improved"}
        Which silhouettes to fit.
    record_layers : bool
    on_lost : callable, optional
        ``on_lost(frame, silhouettes) -> (D,) ndarray or None``.
    """

    def __init__(
        self,
        tracker: BodyTracker,
        cameras: Sequence[str],
        kind: str = "improved",
        record_layers: bool = False,
        on_lost: Callable[[int, list[np.ndarray]], np.ndarray | None] | None = None,
    ) -> None:
        self.tracker = tracker
        self.cameras = list(cameras)
        self.kind = kind
        self.record_layers = record_layers
        self.on_lost = on_lost

    def process(self, packet: FramePacket) -> None:
        scale = self.tracker.config.scale
        sils = [
            block_downsample(packet.data["silhouettes"][c][self.kind], scale) for c in self.cameras
        ]
        layers: list[LayerSnapshot] = []

        def on_layer(m: int, particles: np.ndarray, log_weights: np.ndarray, beta: float) -> None:
            w = np.exp(log_weights - np.max(log_weights))
            layers.append(LayerSnapshot(m, particles[:, :3].copy(), w / w.sum(), beta))

        images = None
        if self.tracker.config.edge_weight > 0.0:
            missing = [c for c in self.cameras if c not in packet.images]
            if missing:
                raise InputError(
                    f"frame {packet.index}: tracker.edge_weight > 0 needs every camera's image; "
                    f"none for camera(s) {missing}"
                )
            images = [packet.images[c] for c in self.cameras]
        callback = on_layer if self.record_layers else None
        est = self.tracker.step(sils, callback, images)
        restarted = False
        if est.lost and self.on_lost is not None:
            full = [packet.data["silhouettes"][c][self.kind] for c in self.cameras]
            state = self.on_lost(packet.index, full)
            if state is not None:
                kept = self.tracker.state_dict()
                lost_layers = list(layers)
                self.tracker.restart(state)
                if self.tracker.config.fit_shape:
                    self.tracker.fit_body(full)
                layers.clear()
                again = self.tracker.step(sils, callback, images)
                if float(np.mean(again.view_costs)) < float(np.mean(est.view_costs)):
                    est, restarted = again, True
                else:  # the restart explains the frame no better: go on as before
                    self.tracker.load_state_dict(kept)
                    self.tracker.hold_off()
                    layers[:] = lost_layers
                    packet.data["restart_rejected"] = True
        packet.data["restarted"] = restarted
        shape = self.tracker.model.shape
        packet.data["estimate"] = est
        packet.data["est_state"] = est.state
        packet.data["est_parts"] = part_endpoints(forward_kinematics(est.state, shape), shape)[0]
        packet.data["est_markers"] = markers(est.state, shape)[0]
        scalars = packet.data.setdefault("scalars", {})
        for k, cam in enumerate(self.cameras):
            scalars[f"theta/{cam}"] = float(est.theta[k])
            scalars[f"view_cost/{cam}"] = float(est.view_costs[k])
        scalars["confidence/cost"] = est.cost
        scalars["confidence/explained"] = est.explained_share
        scalars["confidence/lost"] = float(est.lost)
        scalars["confidence/restarted"] = float(restarted)
        if self.record_layers:
            packet.data["layers"] = layers


def pose_errors(
    estimate: np.ndarray, truth: np.ndarray, cameras: Sequence[Camera]
) -> tuple[np.ndarray, np.ndarray]:
    """HumanEva errors of markers (T, 15, 3) against the truth (T, 15, 3), mm.

    Returns the 3-D error per frame (T,) mm and the 2-D error per frame and view (T, K) px,
    both markers projected with the project's own lens model.
    """
    estimate, truth = np.asarray(estimate, float), np.asarray(truth, float)
    e3 = pose_error_3d(estimate, truth)
    e2 = np.empty((len(e3), len(cameras)))
    n = estimate.shape[-2]
    for k, cam in enumerate(cameras):
        a = cam.project(estimate.reshape(-1, 3)).reshape(-1, n, 2)
        b = cam.project(truth.reshape(-1, 3)).reshape(-1, n, 2)
        e2[:, k] = pose_error_2d(a, b)
    return e3, e2


class PoseErrorStage:
    """The estimate's HumanEva errors against the ground truth, when the packet has it.

    Reads ``est_markers`` and ``gt_markers`` (15, 3); adds ``errors`` ((K + 1,) ndarray: the
    3-D error mm, then the 2-D error px per view), ``scalars["error_3d_mm"]`` and
    ``scalars["error_2d_px/<cam>"]``.

    Parameters
    ----------
    cameras : sequence of Camera
    decimals : int, optional
        Measure the estimate rounded as a table writes it (``"%.<decimals>f"``), so that the
        errors recomputed from that table are the same numbers.
    """

    def __init__(self, cameras: Sequence[Camera], decimals: int | None = None) -> None:
        self.cameras = list(cameras)
        self.decimals = decimals

    def process(self, packet: FramePacket) -> None:
        truth = packet.data.get("gt_markers")
        if truth is None or "est_markers" not in packet.data:
            return
        est = np.asarray(packet.data["est_markers"], dtype=np.float64)
        if self.decimals is not None:
            fmt = f"%.{self.decimals}f"
            est = np.array([float(fmt % v) for v in est.ravel()]).reshape(est.shape)
        e3, e2 = pose_errors(est[None], truth[None], self.cameras)
        packet.data["errors"] = np.concatenate([e3, e2[0]])
        scalars = packet.data.setdefault("scalars", {})
        scalars["error_3d_mm"] = float(e3[0])
        for k, cam in enumerate(self.cameras):
            scalars[f"error_2d_px/{cam.name}"] = float(e2[0, k])
