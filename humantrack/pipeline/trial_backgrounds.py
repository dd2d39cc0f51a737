"""Backgrounds from the other trials of a session (``background.other_trials``).

Opens the sequence folders of the other trials, checks that each camera is the tracked trial's
camera (same pose and intrinsics; the frame size may differ by less than one 16-pixel codec
block, as :mod:`humantrack.io.convert` accepts), estimates each trial's plate-free background
and combines them with :func:`humantrack.silhouette.other_trials.combine_trials`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from humantrack.camera import Camera
from humantrack.errors import SequenceError
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.other_trials import TrialFrames, combine_trials
from humantrack.silhouette.plate_free import (
    PlateFreeBackground,
    background_without_plates,
    gather_frames,
    sample_indices,
)

__all__ = ["open_other_trials", "same_rig", "sampled_frames", "fit_to_size", "session_background"]

#: Largest difference in the principal point or focal length, pixels, and in the pose (mm or
#: rotation-matrix entries), for two trials' cameras to count as one.
_SAME_PIXELS = 0.5
_SAME_POSE = (1.0, 1e-4)


def open_other_trials(sequence: SequenceFolder, folders: Sequence[str]) -> list[SequenceFolder]:
    """The other trials' sequence folders, opened at the tracked sequence's working size.

    Parameters
    ----------
    sequence : Sequence
        The tracked trial.
    folders : sequence of str
        Paths, relative to the tracked sequence's folder or absolute.

    Raises
    ------
    SequenceError
        If a folder is no sequence, or lacks one of the tracked trial's cameras, or a camera
        is calibrated differently (names the trial and the camera).
    """
    working = max(max(c.size) for c in sequence.cameras)
    full = max(max(c.size) for c in sequence.full_cameras)
    out = []
    for folder in folders:
        path = Path(folder)
        path = path if path.is_absolute() else sequence.root / path
        other = SequenceFolder(path, working_size=0 if working == full else working)
        by_name = dict(zip(other.camera_names, other.full_cameras, strict=True))
        for cam in sequence.full_cameras:
            if cam.name not in by_name:
                raise SequenceError(
                    f"background.other_trials: trial {path} has no camera {cam.name} "
                    f"(it has {', '.join(other.camera_names)})",
                    path=path,
                    camera=cam.name,
                )
            _check_same_camera(cam, by_name[cam.name], path)
        out.append(other)
    return out


def _same_camera(cam: Camera, other: Camera) -> bool:
    k, ko = np.asarray(cam.K), np.asarray(other.K)
    return bool(
        np.abs(k - ko).max() <= _SAME_PIXELS
        and np.abs(np.asarray(cam.t) - np.asarray(other.t)).max() <= _SAME_POSE[0]
        and np.abs(np.asarray(cam.R) - np.asarray(other.R)).max() <= _SAME_POSE[1]
        and all(abs(a - b) < 16 for a, b in zip(cam.size, other.size, strict=True))
    )


def same_rig(cameras: Sequence[Camera], others: Sequence[Camera]) -> bool:
    """True when every camera of ``cameras`` is in ``others`` by name and is the same camera
    (intrinsics within 0.5 px, pose within 1 mm, size within one 16-pixel block): two trials
    filmed by one rig, whose backgrounds can be shared."""
    by_name = {c.name: c for c in others}
    return all(c.name in by_name and _same_camera(c, by_name[c.name]) for c in cameras)


def _check_same_camera(cam: Camera, other: Camera, path: Path) -> None:
    if not _same_camera(cam, other):
        raise SequenceError(
            f"background.other_trials: camera {cam.name} of trial {path} is calibrated "
            "differently from the tracked trial's (intrinsics, pose or a size more than one "
            "16-pixel block apart); only trials filmed by the same cameras can share a "
            "background",
            path=path,
            camera=cam.name,
        )


def sampled_frames(source, indices: np.ndarray) -> np.ndarray:
    """The frames of one camera at ``indices``, stacked (:func:`gather_frames`'s result).

    The source's other frames are decoded but neither converted nor reduced
    (``FrameSource.frames_at``), so sampling 100 of 242 frames costs less than reading all.

    Parameters
    ----------
    source : FrameSource or ClippedSource
        One camera of a sequence (``sequence.sources[camera]``).
    indices : (S,) array of int, increasing
        :func:`~humantrack.silhouette.plate_free.sample_indices`.

    Returns
    -------
    (S', H, W, 3) ndarray of uint8
        S' <= S: indices past the source's end are missing.
    """
    indices = np.asarray(indices)
    chosen = (img for _, img in source.frames_at(indices))
    return gather_frames(chosen, np.arange(len(indices)))


def fit_to_size(frames: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Frames brought to another (width, height) by cropping or padding on the right and bottom.

    Two trials' videos of one camera may differ by a few columns the codec cropped off the
    right (:mod:`humantrack.io.convert`); the principal point is the same, so the pixels that
    both have line up from the top left.

    Parameters
    ----------
    frames : (S, H, W, 3) ndarray of uint8
    size : (width, height)

    Returns
    -------
    frames : (S, height, width, 3) ndarray of uint8
        Padded by repeating the last column or row.
    padded : (height, width) ndarray of bool
        The pixels the frames did not have.
    """
    width, height = int(size[0]), int(size[1])
    out = frames[:, :height, :width]
    pad_h, pad_w = height - out.shape[1], width - out.shape[2]
    padded = np.zeros((height, width), bool)
    if pad_h or pad_w:
        out = np.pad(out, ((0, 0), (0, pad_h), (0, pad_w), (0, 0)), mode="edge")
        padded[height - pad_h :, :] = True
        padded[:, width - pad_w :] = True
    return np.ascontiguousarray(out), padded


def session_background(
    sequence: SequenceFolder,
    others: Sequence[SequenceFolder],
    camera: str,
    config: SilhouetteConfig,
    *,
    progress: Callable[[str, int, int], None] | None = None,
) -> PlateFreeBackground:
    """One camera's plate-free background from the tracked trial and the other trials.

    Parameters
    ----------
    sequence : Sequence
        The tracked trial.
    others : sequence of Sequence
        From :func:`open_other_trials`.
    camera : str
    config : SilhouetteConfig
    progress : callable, optional
        ``progress(label, done, total)``, labelled ``"background <camera> (<trial>)"``.

    Returns
    -------
    PlateFreeBackground
    """
    size = next(c.size for c in sequence.cameras if c.name == camera)
    trials = []
    for i, seq in enumerate([sequence, *others]):
        indices = sample_indices(seq.n_frames, config.background)
        frames = sampled_frames(seq.sources[camera], indices)
        frames, padded = fit_to_size(frames, size)
        label = f"background {camera}" + ("" if i == 0 else f" ({seq.root.name})")
        estimate = background_without_plates(frames, config, progress=progress, label=label)
        if padded.any():
            estimate = _with_unknown(estimate, padded)
        trials.append(TrialFrames(estimate, frames, seq.root.name))
    return combine_trials(trials)


def _with_unknown(estimate: PlateFreeBackground, extra: np.ndarray) -> PlateFreeBackground:
    return dataclasses.replace(estimate, unknown=estimate.unknown | extra)
