"""Read a HumanEva-I or HumanEva-II trial as a sequence (docs/humaneva-layout.md).

One subject folder of the dataset holds::

    S2/Image_Data/Combo_1_(C1).avi          one video per trial and camera
    S2/Calibration_Data/C1.cal              one .cal per camera (toolbox ReadSpicaCalib.m)
    S2/Mocap_Data/Combo_1.mat, S2.mp        markers of the trial; the subject's measurements
    S2/Sync_Data/Combo_1_(C1).ofs           HumanEva-I: software synchronisation per camera
    S2/Background/Background_1_(C1).avi     background plates (also looked for in Image_Data/
                                            and in ../Background/)

Synchronisation, as the toolbox does it: with ``Sync_Data/<trial>_(<camera>).ofs`` (three
numbers: image start ``im_st``, mocap start ``mc_st``, ratio ``mc_sc``, 1-based MATLAB frame
numbers), image frame i of that camera is mocap frame ``mc_st + (i - im_st) mc_sc``. Without it
(HumanEva-II, hardware synchronised at 60 Hz video / 120 Hz mocap), video frame i is mocap frame
``2 i``. Cameras whose sync differs are aligned on the mocap timeline: each starts at the video
frame nearest to the common start, and the first camera's mocap time is the ground truth's.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from humantrack.camera import Camera, read_humaneva_cal
from humantrack.errors import CalibrationError, MocapError, SequenceError
from humantrack.io.humaneva_mocap import (
    MocapMarkers,
    lost_labels,
    markers_at,
    read_actor_mp,
    read_mocap_mat,
    virtual_markers,
)
from humantrack.io.multiview import ClippedSource, ForeignSequence, check_sizes
from humantrack.io.sequence import FrameSource, SequenceInfo

__all__ = [
    "HUMANEVA_FPS",
    "HARDWARE_MOCAP_RATIO",
    "SyncParameters",
    "is_humaneva_subject",
    "humaneva_trials",
    "read_ofs",
    "open_humaneva",
]

HUMANEVA_FPS = 60.0
HARDWARE_MOCAP_RATIO = 2.0
_VIDEO_NAME = re.compile(r"^(?P<trial>.+)_\((?P<camera>[^()]+)\)\.avi$", re.IGNORECASE)


def _child(folder: Path, name: str) -> Path | None:
    """The entry of ``folder`` named ``name``, compared without case (HumanEva spells
    ``Calibration_Data`` and ``Calibration_DATA``)."""
    exact = folder / name
    if exact.exists():
        return exact
    if not folder.is_dir():
        return None
    for entry in folder.iterdir():
        if entry.name.lower() == name.lower():
            return entry
    return None


def is_humaneva_subject(folder: str | Path) -> bool:
    """Whether ``folder`` looks like a HumanEva subject folder (Image_Data and
    Calibration_Data)."""
    folder = Path(folder)
    return bool(_child(folder, "Image_Data") and _child(folder, "Calibration_Data"))


def humaneva_trials(subject_dir: str | Path) -> dict[str, list[str]]:
    """Trials of a subject folder and the cameras with a video of each, from Image_Data."""
    images = _child(Path(subject_dir), "Image_Data")
    trials: dict[str, list[str]] = {}
    if images is None:
        return trials
    for path in sorted(images.iterdir()):
        m = _VIDEO_NAME.match(path.name)
        if m and not m.group("trial").lower().startswith("background"):
            trials.setdefault(m.group("trial"), []).append(m.group("camera"))
    return trials


class SyncParameters:
    """One camera's video-to-mocap frame map, 0-based: ``mocap = mocap_start + (video -
    video_start) * ratio``."""

    def __init__(self, video_start: float, mocap_start: float, ratio: float) -> None:
        self.video_start = float(video_start)
        self.mocap_start = float(mocap_start)
        self.ratio = float(ratio)

    def mocap_frame(self, video_frame: float | np.ndarray) -> float | np.ndarray:
        return self.mocap_start + (video_frame - self.video_start) * self.ratio

    def video_frame(self, mocap_frame: float) -> float:
        return self.video_start + (mocap_frame - self.mocap_start) / self.ratio


def read_ofs(path: str | Path, camera: str | None = None) -> SyncParameters:
    """Read a HumanEva ``.ofs`` sync file: ``im_st mc_st mc_sc`` (1-based frame numbers).

    Raises
    ------
    SequenceError
        Not exactly three finite numbers, or a non-positive ratio.
    """
    path = Path(path)
    tokens = path.read_text(encoding="utf-8", errors="replace").split()
    try:
        values = [float(t) for t in tokens]
    except ValueError:
        bad = next(t for t in tokens if not _is_float(t))
        raise SequenceError(
            f"expected numbers (im_st mc_st mc_sc), found {bad!r}", path=path, camera=camera
        ) from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise SequenceError(
            f"expected 3 numbers (image start frame, mocap start frame, mocap frames per image "
            f"frame), found {len(values)}: {tokens[:6]}",
            path=path,
            camera=camera,
        )
    if values[2] <= 0:
        raise SequenceError(
            f"expected a positive mocap-to-image ratio, found {values[2]}",
            path=path,
            camera=camera,
            field="mc_sc",
        )
    return SyncParameters(values[0] - 1.0, values[1] - 1.0, values[2])


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _background(subject_dir: Path, camera: str) -> Path | None:
    pattern = re.compile(rf"^background.*_\({re.escape(camera)}\)\.avi$", re.IGNORECASE)
    for folder in (
        _child(subject_dir, "Background"),
        _child(subject_dir, "Image_Data"),
        _child(subject_dir.parent, "Background"),
    ):
        if folder is not None and folder.is_dir():
            found = sorted(p for p in folder.iterdir() if pattern.match(p.name))
            if found:
                return found[0]
    return None


def _pick_trial(subject_dir: Path, trial: str | None) -> tuple[str, list[str]]:
    trials = humaneva_trials(subject_dir)
    if not trials:
        raise SequenceError(
            "no trial videos: expected Image_Data/<Action>_<trial>_(<camera>).avi",
            path=subject_dir,
        )
    if trial is None:
        if len(trials) > 1:
            raise SequenceError(
                f"several trials here, choose one with --trial: {', '.join(sorted(trials))}",
                path=subject_dir,
            )
        trial = next(iter(trials))
    if trial not in trials:
        raise SequenceError(
            f"no videos of trial {trial!r}; the trials are {', '.join(sorted(trials))}",
            path=subject_dir,
        )
    return trial, trials[trial]


def _pick_cameras(
    subject_dir: Path, trial: str, with_video: list[str], cameras: list[str] | None
) -> list[str]:
    """The cameras to read: ``cameras``, or every camera with a video of the trial in name
    order; raises SequenceError naming a camera without one."""
    names = sorted(with_video) if cameras is None else list(cameras)
    unknown = [c for c in names if c not in with_video]
    if unknown:
        raise SequenceError(
            f"no video of trial {trial} for camera(s) {', '.join(unknown)}; cameras with one: "
            f"{', '.join(sorted(with_video))}",
            path=_child(subject_dir, "Image_Data"),
            camera=unknown[0],
        )
    return names


def _open_cameras(
    subject_dir: Path, trial: str, names: list[str]
) -> tuple[dict[str, FrameSource], list[Camera], dict[str, SyncParameters], bool]:
    """Per camera of ``names``: its video, its calibration and its video-to-mocap map, and
    whether any camera has a ``.ofs`` file (software synchronisation)."""
    images = _child(subject_dir, "Image_Data")
    calib_dir = _child(subject_dir, "Calibration_Data")
    sync_dir = _child(subject_dir, "Sync_Data")
    raw: dict[str, FrameSource] = {}
    cams = []
    syncs: dict[str, SyncParameters] = {}
    for name in names:
        video = images / f"{trial}_({name}).avi"
        src = FrameSource(video, name)
        cal = _child(calib_dir, f"{name}.cal")
        if cal is None:
            raise CalibrationError(
                f"no calibration: expected {calib_dir / (name + '.cal')}",
                path=calib_dir,
                camera=name,
            )
        cams.append(read_humaneva_cal(cal, name, size=src.size()))
        ofs = _child(sync_dir, f"{trial}_({name}).ofs") if sync_dir is not None else None
        syncs[name] = (
            read_ofs(ofs, name) if ofs is not None else SyncParameters(0, 0, HARDWARE_MOCAP_RATIO)
        )
        raw[name] = src
    software = sync_dir is not None and any(
        _child(sync_dir, f"{trial}_({n}).ofs") is not None for n in names
    )
    return raw, cams, syncs, software


def _align(
    names: list[str], syncs: dict[str, SyncParameters], raw: dict[str, FrameSource]
) -> tuple[dict[str, int], float, int]:
    """Align the cameras on the mocap timeline. Returns each camera's first video frame (the
    one nearest to the latest camera start), the largest difference of those frames' mocap
    times from the first camera's (mocap frames) and the number of frames every camera has
    from there."""
    start_mocap = max(
        syncs[n].mocap_frame(max(0.0, math.ceil(syncs[n].video_start))) for n in names
    )
    offsets = {n: int(round(syncs[n].video_frame(start_mocap))) for n in names}
    m0 = syncs[names[0]].mocap_frame(offsets[names[0]])
    spread = max(abs(syncs[n].mocap_frame(offsets[n]) - m0) for n in names)
    count = min(raw[n].n_frames - offsets[n] for n in names)
    return offsets, spread, count


def _read_mocap(
    subject_dir: Path, trial: str
) -> tuple[MocapMarkers | None, np.ndarray | None, np.ndarray | None]:
    """The trial's mocap with its virtual markers and their validity (see
    :func:`~humantrack.io.humaneva_mocap.virtual_markers`), or three None without
    ``Mocap_Data/<trial>.mat``."""
    mocap_path = _child(subject_dir, "Mocap_Data")
    mat = None if mocap_path is None else _child(mocap_path, f"{trial}.mat")
    if mat is None:
        return None, None, None
    mocap = read_mocap_mat(mat)
    actor = read_actor_mp(
        _child(mocap_path, f"{subject_dir.name}.mp") or mocap_path / f"{subject_dir.name}.mp"
    )
    markers, valid = virtual_markers(mocap, actor)
    return mocap, markers, valid


def _mocap_overlap(ref: SyncParameters, first: int, count: int, mocap_frames: int) -> int:
    """Of the ``count`` frames from video frame ``first`` of the reference camera, how many
    map into the mocap (both mocap frames they interpolate exist)."""
    ks = np.arange(max(count, 0))
    in_range = np.floor(ref.mocap_frame(first + ks)) + 1 <= mocap_frames - 1
    in_range &= ref.mocap_frame(first + ks) >= 0
    return int(np.argmin(in_range)) if not in_range.all() else len(ks)


def _truth_joints(
    mocap: MocapMarkers,
    markers: np.ndarray,
    valid: np.ndarray,
    ref: SyncParameters,
    first: int,
    start: int,
    n: int,
) -> np.ndarray:
    """The 15 markers (n, 15, 3) mm at the mocap times of the reference camera's video frames
    ``first`` to ``first + n - 1`` (frames ``start`` to ``start + n - 1`` of the trial's
    synchronised timeline); raises MocapError at the first frame without complete markers."""
    times = ref.mocap_frame(first + np.arange(n))
    joints, ok = markers_at(markers, valid, times)
    if not ok.all():
        k = int(np.argmin(ok))
        lo = int(np.floor(times[k]))
        lost = lost_labels(mocap, lo) or lost_labels(mocap, min(lo + 1, mocap.n_frames - 1))
        raise MocapError(
            f"no complete markers for video frame {first + k} (mocap "
            f"frame {times[k]:g}, 0-based): "
            + (f"lost {', '.join(lost)}" if lost else "a segment frame is not orthonormal")
            + "; choose frames without gaps (--frames START:STOP) or convert without ground "
            "truth (--no-truth)",
            path=mocap.path,
            frame=start + k,
        )
    return joints


def _backgrounds(subject_dir: Path, names: list[str], cams: list[Camera]) -> dict[str, FrameSource]:
    """The background plates of every camera that has some, at its calibrated size."""
    backgrounds = {}
    for name in names:
        plate = _background(subject_dir, name)
        if plate is not None:
            backgrounds[name] = FrameSource(plate, name, tuple(cams[names.index(name)].size))
    return backgrounds


def open_humaneva(
    subject_dir: str | Path,
    trial: str | None = None,
    *,
    cameras: list[str] | None = None,
    frames: tuple[int, int | None] | None = None,
    truth: bool = True,
) -> ForeignSequence:
    """Open one HumanEva trial as a sequence with ground truth (see the module notes).

    Parameters
    ----------
    subject_dir : str or Path
        The subject folder, e.g. ``HumanEva_II/S2``.
    trial : str, optional
        ``<Action>_<trial>``, e.g. ``Combo_1``; needed when there are several.
    cameras : list of str, optional
        Default: every camera with a video of the trial, in name order.
    frames : (start, stop), optional
        Frames of the synchronised timeline to keep; stop None for all.
    truth : bool, default True
        Read the mocap (when the trial has it) and build the 15 markers per frame.

    Raises
    ------
    SequenceError, CalibrationError, MocapError
        Naming the file (and camera or frame) and what was expected.
    """
    subject_dir = Path(subject_dir)
    trial, with_video = _pick_trial(subject_dir, trial)
    names = _pick_cameras(subject_dir, trial, with_video, cameras)
    images = _child(subject_dir, "Image_Data")
    raw, cams, syncs, software = _open_cameras(subject_dir, trial, names)
    offsets, spread, count = _align(names, syncs, raw)
    ref = syncs[names[0]]
    mocap = markers = valid = None
    if truth:
        mocap, markers, valid = _read_mocap(subject_dir, trial)
    if markers is not None:
        count = _mocap_overlap(ref, offsets[names[0]], count, mocap.n_frames)
    start, stop = (0, None) if frames is None else frames
    stop = count if stop is None else stop
    if not 0 <= start < stop <= count:
        raise SequenceError(
            f"frames {start}:{stop} requested; the synchronised trial has frames 0:{count}"
            + (" (cameras and mocap overlap)" if markers is not None else ""),
            path=images,
        )
    n = stop - start
    sources = {name: ClippedSource(raw[name], offsets[name] + start, n) for name in names}
    check_sizes(cams, sources)
    truth_table = None
    if markers is not None:
        first = offsets[names[0]] + start
        truth_table = (np.arange(n), _truth_joints(mocap, markers, valid, ref, first, start, n))
    backgrounds = _backgrounds(subject_dir, names, cams)
    source = {
        "dataset": "HumanEva",
        "subject": subject_dir.name,
        "trial": trial,
        "sync": "software (Sync_Data/*.ofs)" if software else "hardware (mocap frame = 2 x video)",
        "first_mocap_frame": float(ref.mocap_frame(offsets[names[0]] + start)),
        "mocap_frames_per_frame": ref.ratio,
        "sync_spread_mocap_frames": float(spread),
        "ground_truth": "none" if truth_table is None else "15 markers from Mocap_Data",
    }
    for name in names:
        source[f"first_video_frame_{name}"] = offsets[name] + start
    info = SequenceInfo(f"{subject_dir.name}_{trial}", HUMANEVA_FPS, n, tuple(names), source)
    return ForeignSequence(subject_dir, info, cams, sources, backgrounds, truth_table)
