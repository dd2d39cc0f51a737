"""Read a sequence folder (docs/sequence-format.md): metadata, cameras, streamed frames, truth.

A :class:`Sequence` checks the folder when opened (metadata, calibration, one frame source per
camera with the declared frame count and calibrated size) and then streams frames one at a time:
it never holds more than one frame per camera.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from humantrack.body.shape import BodyShape
from humantrack.camera import camera_at_size, read_calibration_toml, resize_frame
from humantrack.camera import working_size as reduced_size
from humantrack.errors import InputError, SequenceError
from humantrack.fileio import atomic_write_text
from humantrack.io import toml_write
from humantrack.io.frame_source import IMAGE_EXTENSIONS, VIDEO_EXTENSIONS, FrameSource
from humantrack.io.tables import read_joints_csv, read_states_csv

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "VIDEO_EXTENSIONS",
    "IMAGE_EXTENSIONS",
    "SequenceInfo",
    "FrameSource",
    "MultiViewFrame",
    "Sequence",
    "write_sequence_info",
    "write_shape_toml",
    "read_shape_toml",
    "frame_file_name",
]

FORMAT_NAME = "humantrack-sequence"
FORMAT_VERSION = 1


def frame_file_name(frame: int, ext: str = ".png") -> str:
    """File name of frame ``frame`` in an image folder: six digits, e.g. ``000042.png``."""
    return f"{frame:06d}{ext}"


@dataclass(frozen=True)
class SequenceInfo:
    """The contents of ``sequence.toml``."""

    name: str
    fps: float
    n_frames: int
    cameras: tuple[str, ...]
    source: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "name": self.name,
            "fps": float(self.fps),
            "n_frames": int(self.n_frames),
            "cameras": list(self.cameras),
        }
        if self.source:
            out["source"] = dict(self.source)
        return out

    @classmethod
    def read(cls, path: str | Path) -> SequenceInfo:
        """Read and check ``sequence.toml``."""
        path = Path(path)
        if not path.is_file():
            raise SequenceError(
                "not a sequence folder: sequence.toml is missing (see docs/sequence-format.md)",
                path=path,
            )
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise SequenceError(f"cannot parse as TOML: {exc}", path=path) from None
        if data.get("format") != FORMAT_NAME:
            raise SequenceError(
                f"expected format = {FORMAT_NAME!r}, found {data.get('format')!r}",
                path=path,
                field="format",
            )
        version = data.get("version")
        if not isinstance(version, int) or isinstance(version, bool) or version != FORMAT_VERSION:
            raise SequenceError(
                f"this humantrack reads version {FORMAT_VERSION}, found {data.get('version')!r}",
                path=path,
                field="version",
            )
        for key, kind in (("name", str), ("fps", (int, float)), ("n_frames", int)):
            if not isinstance(data.get(key), kind) or isinstance(data.get(key), bool):
                raise SequenceError(
                    f"expected {key} to be a {getattr(kind, '__name__', 'number')}, found "
                    f"{data.get(key)!r}",
                    path=path,
                    field=key,
                )
        for key in ("fps", "n_frames"):
            if not (math.isfinite(data[key]) and data[key] > 0):
                raise SequenceError(
                    f"expected {key} to be positive, found {data[key]!r}", path=path, field=key
                )
        cams = data.get("cameras")
        if not (isinstance(cams, list) and cams and all(isinstance(c, str) and c for c in cams)):
            raise SequenceError(
                f"expected cameras to be a list of names, found {cams!r}",
                path=path,
                field="cameras",
            )
        if len(set(cams)) != len(cams):
            raise SequenceError(f"camera names repeat: {cams}", path=path, field="cameras")
        unusable = [c for c in cams if c in (".", "..") or any(ch in c for ch in "/\\\0")]
        if unusable:
            raise SequenceError(
                f"camera names must be usable as file names, found {unusable}",
                path=path,
                field="cameras",
            )
        if not isinstance(data.get("source", {}), dict):
            raise SequenceError(
                f"expected [source] to be a table, found {data['source']!r}",
                path=path,
                field="source",
            )
        return cls(
            name=data["name"],
            fps=float(data["fps"]),
            n_frames=int(data["n_frames"]),
            cameras=tuple(cams),
            source=dict(data.get("source", {})),
        )


def write_sequence_info(root: str | Path, info: SequenceInfo) -> Path:
    """Write ``root/sequence.toml`` (atomically); returns its path."""
    path = Path(root) / "sequence.toml"
    atomic_write_text(path, toml_write.dumps(info.to_dict()))
    return path


def write_shape_toml(path: str | Path, shape: BodyShape) -> None:
    """Write a body shape as TOML (see docs/sequence-format.md)."""
    atomic_write_text(path, toml_write.dumps(shape.to_dict()))


def read_shape_toml(path: str | Path) -> BodyShape:
    """Read a body shape written by :func:`write_shape_toml`."""
    path = Path(path)
    try:
        return BodyShape.from_dict(tomllib.loads(path.read_text(encoding="utf-8")))
    except (tomllib.TOMLDecodeError, TypeError, ValueError) as exc:
        raise SequenceError(f"not a valid body shape: {exc}", path=path) from None


@dataclass
class MultiViewFrame:
    """One synchronised frame: index and an RGB image (H, W, 3) uint8 per camera.

    ``full_images`` holds, when asked for (:meth:`Sequence.frames_with_full`), the same frames
    at the files' own size for the cameras whose frames were reduced to the working size
    (camera name to (H, W, 3) uint8); it is empty otherwise.
    """

    index: int
    images: dict[str, np.ndarray]
    full_images: dict[str, np.ndarray] = field(default_factory=dict)


def _find_source(root: Path, camera: str, video_dir: str, image_dir: str) -> Path | None:
    videos = [root / video_dir / f"{camera}{ext}" for ext in VIDEO_EXTENSIONS]
    videos = [v for v in videos if v.is_file()]
    folder = root / image_dir / camera if image_dir else root / video_dir / camera
    found = videos + ([folder] if folder.is_dir() else [])
    if len(found) > 1:
        raise SequenceError(
            f"more than one frame source: {', '.join(str(p) for p in found)}; keep one",
            path=root,
            camera=camera,
        )
    return found[0] if found else None


def stream_frames(
    sources: Mapping[str, FrameSource],
    cameras: tuple[str, ...] | list[str],
    start: int = 0,
    stop: int | None = None,
    full: bool = False,
    with_full: bool = False,
    step: int = 1,
) -> Iterator[MultiViewFrame]:
    """Synchronised frames ``start`` to ``stop`` (exclusive) of one source per camera, streamed;
    every source is closed when the stream ends or is abandoned. With ``full``, the frames at
    the files' own size instead of the working size (sources that have one). With
    ``with_full``, the working-size frames and, in ``full_images``, the full-size frames they
    were reduced from (:meth:`FrameSource.frame_pairs`: each frame decoded once). With
    ``step`` > 1 (working-size frames only), every ``step``-th frame from ``start``, the
    others not converted nor reduced (:meth:`FrameSource.frames`)."""
    if step != 1 and (full or with_full):
        raise InputError("frames: step applies to the working-size frames only")
    if with_full:
        iters = [sources[c].frame_pairs(start, stop) for c in cameras]
    elif step != 1:
        iters = [sources[c].frames(start, stop, step=step) for c in cameras]
    else:
        iters = [
            sources[c].frames(start, stop, full=True) if full else sources[c].frames(start, stop)
            for c in cameras
        ]
    try:
        for items in zip(*iters, strict=True):
            frame = MultiViewFrame(
                items[0][0], {c: item[1] for c, item in zip(cameras, items, strict=True)}
            )
            if with_full:
                frame.full_images = {
                    c: item[2]
                    for c, item in zip(cameras, items, strict=True)
                    if item[2] is not None
                }
            yield frame
    finally:
        for it in iters:
            it.close()


class StreamedViews:
    """What every multi-view sequence reader shares: ``info`` (:class:`SequenceInfo`) and
    ``sources`` (camera name -> :class:`FrameSource`-like) set by the subclass, and from them
    the frame count, camera names and the synchronised frame stream."""

    info: SequenceInfo
    sources: dict

    @property
    def n_frames(self) -> int:
        return self.info.n_frames

    @property
    def camera_names(self) -> tuple[str, ...]:
        return self.info.cameras

    def frames(
        self, start: int = 0, stop: int | None = None, step: int = 1
    ) -> Iterator[MultiViewFrame]:
        """Stream synchronised frames ``start`` to ``stop`` (exclusive); with ``step`` > 1
        every ``step``-th of them from ``start`` (the others decoded but not converted)."""
        return stream_frames(self.sources, self.camera_names, start, stop, step=step)


class Sequence(StreamedViews):
    """An opened, checked sequence folder.

    Parameters
    ----------
    root : str or Path
    working_size : int
        The longest side, pixels, frames larger than that are reduced to when read
        (:func:`humantrack.camera.working_size`); 0 keeps the full size.

    Attributes
    ----------
    root : Path
    info : SequenceInfo
    cameras : list of Camera
        In the order of ``info.cameras``, at the working size (the frames :meth:`frames`
        streams, the background plates and the ground-truth masks have that size).
    full_cameras : list of Camera
        The calibration as written, for the full-size frames of :meth:`full_frames`.
    sources : dict of str to FrameSource
    """

    def __init__(self, root: str | Path, working_size: int = 0) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise SequenceError("sequence folder not found", path=self.root)
        self.info = SequenceInfo.read(self.root / "sequence.toml")
        calib_path = self.root / "calibration.toml"
        if not calib_path.is_file():
            raise SequenceError("calibration.toml is missing", path=calib_path)
        by_name = {c.name: c for c in read_calibration_toml(calib_path)}
        missing = [c for c in self.info.cameras if c not in by_name]
        if missing:
            raise SequenceError(
                f"no calibration for camera(s) {', '.join(missing)}; the file has "
                f"{', '.join(by_name) or 'none'}",
                path=calib_path,
                camera=missing[0],
            )
        self.full_cameras = [by_name[c] for c in self.info.cameras]
        self.cameras = [
            camera_at_size(c, reduced_size(c.size, working_size)) for c in self.full_cameras
        ]
        self.sources: dict[str, FrameSource] = {}
        counts = {}
        for cam, work in zip(self.full_cameras, self.cameras, strict=True):
            where = _find_source(self.root, cam.name, "video", "images")
            if where is None:
                raise SequenceError(
                    f"no frames: expected video/{cam.name}.avi (or another video extension) or "
                    f"an image folder images/{cam.name}/",
                    path=self.root,
                    camera=cam.name,
                )
            src = FrameSource(where, cam.name, cam.size, work.size)
            found = src.size()
            if found != tuple(cam.size):
                raise SequenceError(
                    f"frames are {found[0]}x{found[1]} but the calibration says "
                    f"{cam.size[0]}x{cam.size[1]}",
                    path=src.path,
                    camera=cam.name,
                )
            self.sources[cam.name] = src
            counts[cam.name] = src.n_frames
        if len(set(counts.values())) > 1 or self.n_frames not in counts.values():
            listing = ", ".join(f"{k}: {v}" for k, v in counts.items())
            odd = next((k for k, v in counts.items() if v != self.n_frames), None)
            raise SequenceError(
                f"cameras must all have n_frames = {self.n_frames} frames; found {listing}",
                path=self.root,
                camera=odd,
                field="n_frames",
            )
        for src in self.sources.values():
            src.check_readable()

    def working_sizes(self) -> dict[str, tuple[tuple[int, int], tuple[int, int]]]:
        """Camera name -> (full (width, height), working (width, height))."""
        return {
            f.name: (tuple(f.size), tuple(w.size))
            for f, w in zip(self.full_cameras, self.cameras, strict=True)
        }

    def full_frames(self, start: int = 0, stop: int | None = None) -> Iterator[MultiViewFrame]:
        """Stream synchronised frames ``start`` to ``stop`` (exclusive) at the files' own size
        (for a recording that shows them; :attr:`full_cameras` goes with them)."""
        return stream_frames(self.sources, self.camera_names, start, stop, full=True)

    def frames_with_full(self, start: int = 0, stop: int | None = None) -> Iterator[MultiViewFrame]:
        """Stream synchronised frames ``start`` to ``stop`` (exclusive) at the working size,
        each with, in ``full_images``, the full-size frames of the cameras whose frames are
        reduced (for a recording that shows them; :attr:`full_cameras` goes with them). Each
        frame is decoded once: the working-size frame is reduced from the full-size one."""
        return stream_frames(self.sources, self.camera_names, start, stop, with_full=True)

    def background(self, camera: str) -> FrameSource | None:
        """The background plates of ``camera``, or None when the sequence has none.

        Raises
        ------
        SequenceError
            Both a video and an image folder, or plates of another size than the camera's.
        """
        where = _find_source(self.root, camera, "background", "")
        if where is None:
            return None
        size = next((tuple(c.size) for c in self.full_cameras if c.name == camera), None)
        work = next((tuple(c.size) for c in self.cameras if c.name == camera), None)
        src = FrameSource(where, camera, size, work)
        if size is not None and src.n_frames > 0 and src.size() != size:
            found = src.size()
            raise SequenceError(
                f"background plates are {found[0]}x{found[1]} but the camera's frames are "
                f"{size[0]}x{size[1]}",
                path=src.path,
                camera=camera,
            )
        return src

    def init_joints(self) -> np.ndarray | None:
        """First-frame markers (15, 3) mm from ``init_joints.csv``, or None."""
        path = self.root / "init_joints.csv"
        if not path.is_file():
            return None
        _, joints = read_joints_csv(path)
        if len(joints) < 1:
            raise SequenceError("expected one row of joints, found none", path=path)
        return joints[0]

    def ground_truth_joints(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(frames (T,), joints (T, 15, 3)) from ``groundtruth/joints.csv``, or None."""
        path = self.root / "groundtruth" / "joints.csv"
        return read_joints_csv(path) if path.is_file() else None

    def ground_truth_states(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(frames (T,), states (T, D)) from ``groundtruth/states.csv``, or None."""
        path = self.root / "groundtruth" / "states.csv"
        return read_states_csv(path) if path.is_file() else None

    def ground_truth_shape(self) -> BodyShape | None:
        """The body shape of ``groundtruth/shape.toml``, or None."""
        path = self.root / "groundtruth" / "shape.toml"
        return read_shape_toml(path) if path.is_file() else None

    def ground_truth_mask(self, camera: str, frame: int, kind: str = "masks") -> np.ndarray | None:
        """Boolean (H, W) mask of ``kind`` ("masks" or "shadows") for one view and frame, at the
        working size (a reduced mask is the area share above one half)."""
        if kind not in ("masks", "shadows"):
            raise InputError(f"kind: expected 'masks' or 'shadows', got {kind!r}")
        path = self.root / "groundtruth" / kind / camera / frame_file_name(frame)
        if not path.is_file():
            return None
        mask = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if mask is None:
            raise SequenceError("cannot decode the mask", path=path, camera=camera, frame=frame)
        work = next((tuple(c.size) for c in self.cameras if c.name == camera), None)
        if work is not None and (mask.shape[1], mask.shape[0]) != work:
            mask = resize_frame(mask, work)
        return mask > 127
