"""Where a track starts: the ground-truth state, the first frame's joints, or the silhouettes.

:func:`choose_start` picks the start of ``humantrack track`` from ``run.start`` and what the
sequence has, before any long work:

``"truth"`` (the default)
    The first frame's state of ``groundtruth/states.csv`` (with ``groundtruth/shape.toml``).
    A sequence without that state starts from ``init_joints.csv`` when it has one, else
    automatically.
``"joints"``
    The state fitted to the 15 markers of ``init_joints.csv``
    (:func:`humantrack.tracking.joints_start.joints_start`; the body measured from them too when
    the sequence has no ``groundtruth/shape.toml``): HumanEva's way to start.
``"auto"``
    Found from frame 0's silhouettes (:func:`humantrack.tracking.auto_start.auto_start`), the
    way the body faces from the walking direction over frames :data:`HEADING_FRAMES`
    (:func:`heading_evidence`), else from the lower cost of the two facings; the log and
    ``start.toml`` (``facing``) say which and why.

A track lost on the way (:attr:`humantrack.tracking.tracker.FrameEstimate.lost`) restarts, with
``tracker.restart_lost``, from the automatic start on that frame's silhouettes
(:func:`lost_track_restart`).

Every start is written to the run folder's ``start.toml`` (``start``, why, its ``warnings``, the
state and what the start measured) and logged; without ``groundtruth/shape.toml`` the body it
started with goes to ``start_shape.toml`` (read back by ``--resume``).
"""

from __future__ import annotations

import logging
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from humantrack.body.layout import DOF_NAMES
from humantrack.body.shape import BodyShape
from humantrack.config import TrackConfig
from humantrack.errors import SequenceError
from humantrack.fileio import atomic_write_text
from humantrack.io import toml_write
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.io.sequence import write_shape_toml
from humantrack.io.truth_frames import frame_rows
from humantrack.pipeline.region_stage import agree_on_frame
from humantrack.pipeline.stages import SilhouetteStage, sequence_packets
from humantrack.progress import LOGGER_NAME
from humantrack.silhouette.view_agreement import ViewAgreementConfig
from humantrack.tracking.auto_start import auto_start, hull_heading
from humantrack.tracking.facing import WalkingHeading
from humantrack.tracking.joints_start import JointsStart, joints_start
from humantrack.tracking.tracker import BodyTracker

__all__ = [
    "START_FILE",
    "START_SHAPE",
    "StartChoice",
    "choose_start",
    "first_masks",
    "find_auto",
    "heading_evidence",
    "lost_track_restart",
]

log = logging.getLogger(LOGGER_NAME)

#: What the start was and found.
START_FILE = "start.toml"
#: The body a start without ``groundtruth/shape.toml`` began with (for ``--resume``).
START_SHAPE = "start_shape.toml"
#: Frames whose visual hulls give the automatic start's walking direction (a fifth of a second
#: at 60 Hz: 170-270 mm at a walk, more at a jog).
HEADING_FRAMES = (0, 3, 6, 9, 12)


@dataclass
class StartChoice:
    """The start of a track, as far as it is known before frame 0 is read.

    Attributes
    ----------
    kind : str
        ``"truth"``, ``"joints"`` or ``"auto"``.
    reason : str
        Why this start, for the log and ``start.toml``.
    shape : BodyShape or None
        The body (None for an automatic start without ``groundtruth/shape.toml``: it is made
        from the silhouettes).
    state : (D,) ndarray or None
        The starting state (None until an automatic start has run).
    truth_state : (D,) ndarray or None
        Frame 0's ground-truth state, when the sequence has one (to log how far a start is).
    joints : JointsStart or None
        The fit to ``init_joints.csv`` of a ``"joints"`` start.
    shape_given : bool
        Whether ``shape`` is the sequence's ``groundtruth/shape.toml``.
    warnings : list of str
        Said in the log and kept in ``start.toml`` and ``run.toml``.
    info : dict
        What the start measured, for ``start.toml``.
    """

    kind: str
    reason: str
    shape: BodyShape | None
    state: np.ndarray | None
    truth_state: np.ndarray | None = None
    joints: JointsStart | None = None
    shape_given: bool = True
    warnings: list[str] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)


def choose_start(seq: SequenceFolder, config: TrackConfig) -> StartChoice:
    """The start ``run.start`` asks for on this sequence (module notes); a ``"joints"`` start is
    fitted here, an automatic one runs later on frame 0's silhouettes (:func:`find_auto`).

    Raises
    ------
    InputError
        ``init_joints.csv`` with a missing column, a cell that is not a finite number, an
        impossible standing height or markers no camera sees (naming the file and the value);
        ``run.start = "joints"`` without the file; a first-frame state without a body shape.
    """
    states = seq.ground_truth_states()
    shape = seq.ground_truth_shape()
    rows = {} if states is None else frame_rows(states[0])  # frame 0's row, wherever it is
    has_state = 0 in rows
    truth = states[1][rows[0]] if has_state else None
    init_path = seq.root / "init_joints.csv"
    kind = config.run.start
    reason = f"run.start = {kind!r}"
    if kind == "truth" and not has_state:
        kind = "joints" if init_path.is_file() else "auto"
        reason = "no first-frame state in groundtruth/states.csv" + (
            ", init_joints.csv is there" if kind == "joints" else " and no init_joints.csv"
        )
    height = config.subject.height
    if kind == "truth":
        if shape is None:
            raise SequenceError(
                "cannot start tracking at the first frame's state of groundtruth/states.csv: "
                "the body shape is missing (expected groundtruth/shape.toml); remove the states "
                'or set run.start = "joints" (from init_joints.csv) or "auto" (from the '
                "silhouettes)",
                path=seq.root / "groundtruth" / "shape.toml",
            )
        choice = StartChoice(kind, reason, shape, truth.copy(), truth)
    elif kind == "joints":
        markers = seq.init_joints()  # checks the columns and cells, naming the file
        if markers is None:
            raise SequenceError(
                'run.start = "joints" needs the first frame\'s 15 markers in init_joints.csv '
                "(docs/sequence-format.md); the sequence has none",
                path=init_path,
            )
        found = joints_start(markers, seq.cameras, shape, height, path=init_path)
        choice = StartChoice(
            kind, reason, found.shape, found.state, truth, found, shape is not None
        )
        choice.info = {
            "marker_stature_mm": found.marker_stature,
            "lengths_fitted": found.lengths_fitted,
            "residual_mean_mm": float(found.residuals.mean()),
            "residual_max_mm": float(found.residuals.max()),
            "views": list(found.views),
        }
        if found.lengths_fitted:
            choice.info["stature_mm"] = found.stature
            choice.info["stature_source"] = "subject.height_mm" if height else "init_joints.csv"
    else:
        choice = StartChoice(kind, reason, shape, None, truth, shape_given=shape is not None)
    if shape is not None and height is not None:
        choice.warnings.append(
            f"subject.height_mm = {height:.0f} is not used: groundtruth/shape.toml gives the body"
        )
    return choice


def first_masks(
    seq: SequenceFolder,
    stage: SilhouetteStage,
    kind: str,
    agreement: ViewAgreementConfig | None = None,
) -> list[np.ndarray]:
    """Frame 0's full-size silhouettes, in camera order, limited to what the views agree on
    when ``agreement`` is given (:func:`humantrack.pipeline.region_stage.agree_on_frame`, the
    grid at the rays' meeting point), as the tracker will see the frames after it."""
    packet = next(iter(sequence_packets(seq, 0, 1)))
    stage.process(packet)
    masks, removed = _frame_masks(packet.data["silhouettes"], seq, kind, agreement)
    if removed:
        log.info(
            "frame 0: the views' agreement removed %s foreground pixels",
            ", ".join(f"{c} {n}" for c, n in removed.items()),
        )
    return masks


def heading_evidence(
    seq: SequenceFolder,
    stage: SilhouetteStage,
    kind: str,
    first: list[np.ndarray],
    agreement: ViewAgreementConfig | None = None,
) -> WalkingHeading:
    """The hull's motion over the frames of :data:`HEADING_FRAMES` that the sequence has
    (frame 0's silhouettes ``first`` as given, the others extracted by ``stage`` and, with
    ``agreement``, limited to what the views agree on as :func:`first_masks` does)."""
    frames = [f for f in HEADING_FRAMES if f < seq.n_frames]
    masks: list[list[np.ndarray]] = [first]
    for packet in sequence_packets(seq, 1, frames[-1] + 1, truth=False):
        if packet.index in frames:
            stage.process(packet)
            masks.append(_frame_masks(packet.data["silhouettes"], seq, kind, agreement)[0])
    return hull_heading(seq.cameras, frames, masks)


def _frame_masks(
    sils: dict, seq: SequenceFolder, kind: str, agreement: ViewAgreementConfig | None
) -> tuple[list[np.ndarray], dict[str, int]]:
    """One frame's ``kind`` silhouettes in camera order, limited to what the views agree on
    when ``agreement`` is given (:func:`agree_on_frame`), and the pixels each camera lost."""
    masks = [sils[c][kind] for c in seq.camera_names]
    if agreement is None:
        return masks, {}
    unknown = [sils[c].get("unknown") for c in seq.camera_names]
    return agree_on_frame(masks, seq.cameras, agreement, unknown)


def find_auto(
    choice: StartChoice,
    seq: SequenceFolder,
    masks,
    config: TrackConfig,
    stage: SilhouetteStage | None = None,
) -> None:
    """Run the automatic start on frame 0's full-size silhouettes ``masks``; fills ``choice``'s
    state, shape, warnings and info. With the silhouette ``stage``, the walking direction over
    the first frames (:func:`heading_evidence`) decides the way the body faces."""
    rng = np.random.default_rng([config.run.seed, 1])  # apart from the tracker's generator
    walking = None
    if stage is not None and seq.n_frames > 1:
        walking = heading_evidence(
            seq, stage, config.run.silhouettes, masks, config.region.agreement
        )
    try:
        found = auto_start(
            choice.shape,
            seq.cameras,
            masks,
            scale=config.tracker.scale,
            rng=rng,
            height_mm=config.subject.height,
            walking=walking,
        )
    except ValueError as exc:
        raise SequenceError(
            f"cannot start tracking: {choice.reason}, and the automatic start found no person "
            f"in frame 0 ({exc})",
            path=seq.root,
        ) from exc
    choice.state, choice.shape = found.state, found.shape
    choice.warnings.extend(found.warnings)
    state = found.state
    log.info(
        "automatic start: pelvis at (%.0f, %.0f, %.0f) mm, yaw %.0f deg, from the %s pose; "
        "cost %.4f; hull %d voxels, %.0f mm tall; body %s",
        *state[:3], np.rad2deg(state[3]), found.search_best, found.cost, len(found.hull.voxels),
        found.hull.height, _body_words(found.stature_source, found.stature),
    )  # fmt: skip
    log.info("automatic start: %s", found.facing.words())
    choice.info = {
        "cost": found.cost,
        "hull_height_mm": found.hull.height,
        "stature_mm": found.stature,
        "stature_source": found.stature_source,
        "search_pose": found.search_best,
        "default_body": not choice.shape_given,
        "facing": found.facing.words(),
        "facing_evidence": found.facing.evidence,
    }


def _body_words(source: str, stature: float) -> str:
    """How the automatic start's body was sized, for the log."""
    return {
        "shape": "of groundtruth/shape.toml",
        "height": f"of Winter's proportions at subject.height_mm = {stature:.0f} mm",
        "hull": f"of Winter's proportions at the hull's height ({stature:.0f} mm)",
        "default": f"the default one as it is ({stature:.0f} mm tall)",
    }[source]


def log_start(choice: StartChoice) -> None:
    """Say in the log where the track starts, how far that is from the truth, and warnings."""
    log.info("start: %s (%s)", choice.kind, choice.reason)
    if choice.joints is not None:
        found = choice.joints
        log.info(
            "start from init_joints.csv: fitted %s; markers %.1f mm off on average (max %.1f); "
            "standing height of the markers %.0f mm; seen by %s",
            "the body's segment lengths and the state" if found.lengths_fitted else "the state",
            found.residuals.mean(), found.residuals.max(), found.marker_stature,
            ", ".join(found.views),
        )  # fmt: skip
    if choice.kind != "truth" and choice.truth_state is not None and choice.state is not None:
        state, truth = choice.state, choice.truth_state
        log.info(
            "%s start against groundtruth/states.csv: pelvis %.0f mm away, yaw %.0f deg",
            choice.kind,
            np.linalg.norm(state[:3] - truth[:3]),
            np.rad2deg(abs((state[3] - truth[3] + np.pi) % (2 * np.pi) - np.pi)),
        )
    for text in choice.warnings:
        log.warning("start: %s", text)


def write_start(out: Path, choice: StartChoice) -> None:
    """``start.toml`` (and ``start_shape.toml`` without a given body) of a chosen start."""
    info = {
        "start": choice.kind,
        "reason": choice.reason,
        "warnings": list(choice.warnings),
        **choice.info,
        "state": dict(zip(DOF_NAMES, np.asarray(choice.state).tolist(), strict=True)),
    }
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / START_FILE, toml_write.dumps(info))
    if not choice.shape_given:
        write_shape_toml(out / START_SHAPE, choice.shape)


def read_start_summary(out: Path) -> dict[str, Any]:
    """``start`` and ``start_warnings`` of a run folder's ``start.toml`` (empty without one)."""
    path = out / START_FILE
    if not path.is_file():
        return {}
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    return {"start": data.get("start", ""), "start_warnings": data.get("warnings", [])}


def lost_track_restart(
    seq: SequenceFolder, tracker: BodyTracker, config: TrackConfig
) -> Callable[[int, list[np.ndarray]], np.ndarray | None]:
    """What the tracker stage calls when the track is lost: the automatic start on the frame's
    full-size silhouettes, with the body the tracker was given (radii fitted at a lost pose
    are not kept) and a generator of its own per frame (so a resumed run restarts identically);
    None, and a warning, when it finds no one."""
    cfg = config.tracker

    def restart(frame: int, masks: list[np.ndarray]) -> np.ndarray | None:
        log.warning(
            "frame %d: the track is lost (doubtful frames in a row: %d, a cost above %.2f or an "
            "explained share below %.2f); restarting from the automatic start",
            frame, cfg.lost_frames, cfg.lost_cost, cfg.lost_explained,
        )  # fmt: skip
        rng = np.random.default_rng([config.run.seed, 2, frame])
        try:
            found = auto_start(tracker.base_shape, seq.cameras, masks, scale=cfg.scale, rng=rng)
        except ValueError as exc:
            log.warning("frame %d: no restart, the automatic start found no one (%s)", frame, exc)
            return None
        log.info(
            "frame %d: restarted at pelvis (%.0f, %.0f, %.0f) mm, yaw %.0f deg, from the %s "
            "pose; cost %.4f",
            frame, *found.state[:3], np.rad2deg(found.state[3]), found.search_best, found.cost,
        )  # fmt: skip
        return found.state

    return restart
